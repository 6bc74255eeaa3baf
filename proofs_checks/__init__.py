"""proofs_checks package."""
