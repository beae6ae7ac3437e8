"""The studio's browser page (HTML, JavaScript, CSS), served by the app at ``/``."""
