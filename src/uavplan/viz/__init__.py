"""Figures (matplotlib) and viewers."""
