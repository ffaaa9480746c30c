"""One training run and its directory: the directory's files and their layout, the only code that
reads or writes them (``rundir``), the training loop with its checkpoints, resume and budget
extension (``train``), several runs stepped together bit for bit as each would go alone
(``lockstep``), and a finished run replayed to check it (``rerun``)."""
