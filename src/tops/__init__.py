"""tops."""
