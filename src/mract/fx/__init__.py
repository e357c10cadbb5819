"""Fixed-point arithmetic: the bit-exact oracle, its bounds and proofs (docs/fixed-point.md)."""
