"""exact_mdps study."""
