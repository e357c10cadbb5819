"""Generation of the golden vectors of the fixed-point chains (`docs/fixed-point.md`) and its CLI.

The closed-loop cases run the float controllers converted to integers on the identified virtual
bench, so generation sits above `control`; the file format and the oracle are `mract.fx`'s."""
