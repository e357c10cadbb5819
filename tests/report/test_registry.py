"""The registry wrapper around every experiment."""

from pathlib import Path

from mract.experiments.registry import REGISTRY, register


def test_experiments_get_an_absolute_out_dir(tmp_path, monkeypatch):
    """`mract reproduce --out reports/` passes a relative folder; experiments that hand it to a
    simulator in another working directory (fpga-tracking's cocotb run) need it absolute."""
    monkeypatch.chdir(tmp_path)
    seen = {}

    @register("probe-out", default_config="none", paper="-", summary="probe", config_kind="none")
    def probe(config, out):
        seen["out"] = out
        return {}

    try:
        REGISTRY["probe-out"].run(None, Path("rel/dir"))
    finally:
        REGISTRY.pop("probe-out")
    assert seen["out"] == tmp_path / "rel" / "dir"
    assert seen["out"].is_dir()


def test_quick_kwargs_are_parameters_of_their_experiment():
    """`mract reproduce` (quick mode) passes each experiment's quick_kwargs to its run function."""
    import inspect

    from mract.experiments.registry import load_all

    load_all()
    quick = {name: exp for name, exp in REGISTRY.items() if exp.quick_kwargs}
    assert len(quick) >= 10
    for name, exp in quick.items():
        params = inspect.signature(exp.run.__wrapped__).parameters
        assert set(exp.quick_kwargs) <= set(params), (name, set(exp.quick_kwargs) - set(params))
