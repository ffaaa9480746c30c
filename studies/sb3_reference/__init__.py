"""sb3_reference study."""
