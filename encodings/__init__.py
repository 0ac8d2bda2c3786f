"""promisecheck.encodings."""
