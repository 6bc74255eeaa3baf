"""paper_repro package."""
