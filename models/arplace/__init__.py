"""The ARPLACE models shipped for the built-in robots (package data; see README.md here)."""
