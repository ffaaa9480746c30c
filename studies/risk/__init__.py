"""risk study."""
