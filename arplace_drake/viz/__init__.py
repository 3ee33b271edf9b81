"""Figures (matplotlib PNGs) and Meshcat drawings and recordings."""
