"""Modular CNC feed-axis simulation (Pislaru, Ford, Freeman) on a lockstep clock."""

__version__ = '0.1.0'
