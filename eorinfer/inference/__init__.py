"""eorinfer.inference."""
