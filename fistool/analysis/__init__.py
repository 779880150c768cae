"""Analysis: figures and reports. Today only the precompute figures (fis_figures)."""
