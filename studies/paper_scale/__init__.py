"""paper_scale study."""
