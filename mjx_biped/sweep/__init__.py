"""Sweeps: one base experiment run over a grid of overrides (`spec`: the sweep file; `report`: its table and plot)."""
