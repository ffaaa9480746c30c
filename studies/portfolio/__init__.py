"""portfolio study."""
