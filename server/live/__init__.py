"""``server.live``: the live 3-D view: sessions and their scenes, live runs, replay, scene geometry."""
