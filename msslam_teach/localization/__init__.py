"""Localization: Bayes filters, grids, particles and the particle filter (book chapters 3-5)."""
