"""hopper_defaults study."""
