"""Committed generated code for the paper's cases (see manifest.json)."""
