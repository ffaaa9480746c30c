"""The speed benchmark (``tops bench``): its protocols and measurements (``measure``) and the
table a protocol's cost makes (``table``)."""
