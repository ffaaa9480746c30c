"""inverted_pendulum study."""
