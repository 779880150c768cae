"""The sim layer of DEVELOPERS.md: not built yet (see the open issues)."""
