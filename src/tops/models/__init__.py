"""Function approximators and what is built on them: the networks (``nets``), the policies, the
critics, their shared interfaces (``protocols``) and the NumPy training kernels (``fast``)."""
