"""The process exit codes of a training run (docs/errors.md lists what leads to each)."""

EXIT_BAD_INPUT = 2  # rejected before anything started; one line on stderr names the key and the fix
EXIT_DIVERGED = 3  # a loss or parameter became non-finite; the last good checkpoint is kept
EXIT_WRITE_FAILED = 4  # a checkpoint could not be written (no space left, the run directory removed)
EXIT_INTERRUPTED = 130  # Ctrl-C or SIGTERM; checkpointed at the next episode boundary
