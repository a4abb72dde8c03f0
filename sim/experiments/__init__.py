"""The paper's experiments, reproduced (docs/experiments.md): `psc experiment NAME`."""
