"""Environments: building them (``factory``), the vector that steps them (``vector``; ``envpool``
for the envpool backend) and how their spaces become network inputs (``spaces``)."""
