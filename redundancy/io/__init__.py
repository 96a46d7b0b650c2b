"""Configs in and results out: the YAML schema, its one-line messages, the builder of a
Problem from a config, and whole-or-nothing output files."""
