"""``server.api``: the HTTP side: app, routers, models, errors, hardening."""
