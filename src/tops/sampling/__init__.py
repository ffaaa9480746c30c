"""From envs to data: the ``Sampler`` and the ``Batch`` it hands an algorithm (with its
minibatches), observation normalisation, and the evaluation loop."""
