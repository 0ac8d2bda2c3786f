"""promisecheck.model."""
