"""tools study."""
