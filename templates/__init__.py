"""Jinja2 templates for the generated C code."""
