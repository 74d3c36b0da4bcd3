"""Bimanual manipulation benchmark: Rust simulator, gymnasium envs, learning code."""

__version__ = "0.1.0"
