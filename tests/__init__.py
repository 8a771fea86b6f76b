"""robotask's tests: one file per module, CLI and pseudo-terminal tests, hostile input, end-to-end runs."""
