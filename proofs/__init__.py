"""promisecheck.proofs."""
