"""eorinfer.drift."""
