"""eorinfer.sky."""
