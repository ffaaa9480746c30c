"""reproduction study."""
