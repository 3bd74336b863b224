"""eorinfer.samplers."""
