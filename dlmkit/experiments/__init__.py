"""Experiments over many runs: sweeps of presets, seeds and settings (local process pool),
their tables and figures. Above :mod:`dlmkit.rl` in the layers; the core never imports it."""
