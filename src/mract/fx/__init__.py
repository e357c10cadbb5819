"""The fixed-point world: the integer oracle of `docs/fixed-point.md` (`oracle`), its error bounds
against the float chains (`bounds`), z3 proofs of its clamps and limits (`proofs`), the C library on
the host and under QEMU (`clib`) and the golden-vector file format (`vectors`). Imports nothing
above `sysid`; `control`, `device` and the experiments build on it."""
