"""eorinfer.results."""
