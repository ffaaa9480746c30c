"""What the algorithms learn, checked against exact optima and closed forms."""
