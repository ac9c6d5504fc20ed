"""Plumbing with no domain knowledge: strict JSON reading, atomic files, text tables, statistics.

Every other room may use it; it imports nothing of SortCell but `app.errors`.
"""
