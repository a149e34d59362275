"""Bundled scenario files (YAML); see docs/scenarios.md."""
