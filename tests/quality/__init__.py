"""Quality tier: planted bugs (mutants) that the cross-checks must catch (STYLE.md)."""
