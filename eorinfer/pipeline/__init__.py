"""End-to-end pipeline and studies: run, compare, tolerance, SBC."""
