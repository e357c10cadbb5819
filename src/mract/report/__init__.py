"""Rendering: console tables, figures, the paper tables and metrics.json. Imports nothing else of mract,
so every layer may draw and write its results with it."""
