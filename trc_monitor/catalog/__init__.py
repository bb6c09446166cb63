"""Typed catalogs of vehicles, track systems and lines, loaded from ``config/`` YAML files."""
