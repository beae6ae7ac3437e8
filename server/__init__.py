"""The studio's outer layer: the ``auv-studio`` command line (and later the HTTP service)."""
