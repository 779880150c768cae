"""The controllers a scenario can name (a module of its own, so the CLI lists them cheaply)."""

CONTROLLERS = ("stand", "baseline-trot", "baseline-walk", "utility")
