"""Seeing results: matplotlib figures and meshcat views (live, or one self-contained HTML page)."""
