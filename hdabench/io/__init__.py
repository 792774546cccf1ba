"""Formats on disk: scene folders, COLMAP text, the suite manifest."""
