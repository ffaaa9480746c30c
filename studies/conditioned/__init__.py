"""The study of one agent conditioned on lam against per-lam agents (docs/studies/conditioned.md)."""
