"""promisecheck.properties."""
