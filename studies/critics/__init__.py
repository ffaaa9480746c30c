"""critics study."""
