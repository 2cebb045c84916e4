"""One config schema: the core's table drives the Python class, the command line and TOML."""

from __future__ import annotations

import dataclasses
import pickle
from pathlib import Path

import pytest

import ddmpc_rs as dd
from ddmpc_rs import _cli_options, _config_doc, _core, cli

SCHEMA = [name for name, *_ in _core.CONFIG_FIELDS]


def test_python_fields_are_the_schema_in_order_with_its_defaults() -> None:
    fields = [f.name for f in dataclasses.fields(dd.MpcConfig)]
    assert fields == SCHEMA
    d = dd.MpcConfig().to_dict()
    for name in SCHEMA:
        expected = _core.DEFAULT_CONFIG[name]
        got = d[name]
        assert (list(got) if isinstance(got, tuple) else got) == expected, name
    assert dd.MpcConfig().native.to_dict() == _core.DEFAULT_CONFIG


def test_native_copy_is_the_validated_config_and_pickles_by_value() -> None:
    cfg = dd.MpcConfig(N=12, max_current=4.0, model="exact")
    native = cfg.native.to_dict()
    assert native["N"] == 12 and native["max_current"] == 4.0 and native["model"] == "exact"
    back = pickle.loads(pickle.dumps(cfg))
    assert back == cfg and back.native == cfg.native
    p = dd.RobotParams(m=3.0)
    assert pickle.loads(pickle.dumps(p)).native.to_dict()["m"] == 3.0


def test_every_schema_field_is_a_command_line_option() -> None:
    parser = cli._parser()
    args = parser.parse_args(
        ["simulate", "-N", "7", "--max-current", "4.5", "--Qy", "1,2,3", "--no-fast-path"]
    )
    cfg = cli.config_from_args(args)
    assert (cfg.N, cfg.max_current, tuple(cfg.Qy), cfg.fast_path) == (7, 4.5, (1, 2, 3), False)
    # unset options keep the schema's default
    assert _core.DEFAULT_CONFIG["T"] == cfg.T
    helptext = parser._subparsers._group_actions[0].choices["simulate"].format_help()  # type: ignore[union-attr]
    for name in SCHEMA:
        assert _cli_options.long_option(name) in helptext, name


def test_toml_uses_the_same_names(tmp_path) -> None:  # type: ignore[no-untyped-def]
    f = tmp_path / "mpc.toml"
    f.write_text("[mpc]\nN = 9\nmax_current = 4.0\nQy = [1.0, 5.0, 5.0]\n")
    cfg = dd.MpcConfig.from_toml(f)
    assert (cfg.N, cfg.max_current, tuple(cfg.Qy)) == (9, 4.0, (1.0, 5.0, 5.0))
    args = cli._parser().parse_args(["simulate", "--config", str(f), "--horizon", "6"])
    assert cli.config_from_args(args).N == 6
    f.write_text("[mpc]\nhorizon = 9\n")
    with pytest.raises(dd.InvalidValueError, match=r"horizon.*known: T, N"):
        dd.MpcConfig.from_toml(f)


def test_limit_and_measured_peak_have_different_names() -> None:
    res = dd.simulate(
        dd.RobotParams(), dd.MpcConfig(max_current=4.0), dd.trajectory.paper_s_curve()
    )
    m = res.metrics()
    assert m["max_current"] == 4.0
    assert m["peak_current_a"] == res.peak_current and "max_current_a" not in m
    assert res.peak_current_between_samples >= res.peak_current


def test_step_status_enum_is_the_cores_list() -> None:
    assert [s.value for s in dd.StepStatus] == list(_core.STEP_STATUSES)


def test_help_describes_every_field_from_the_core_doc_comment() -> None:
    doc = dd.MpcConfig.__doc__ or ""
    flat = " ".join(doc.split())
    for f in _config_doc.fields():
        assert f.details.strip(), f.name
        assert f"\n    {f.name} : " in doc, f.name
        # the entry's text is the core's doc comment, without rustdoc's link syntax
        assert " ".join(_config_doc.prose(f.details).split()) in flat, f.name
    assert "](" not in doc and "\\[" not in doc and "Self::" not in doc
    assert "accepts 1..=500" in flat and "read by the estimator" in flat


def test_docs_config_md_is_the_schema_as_the_core_declares_it() -> None:
    path = Path(__file__).resolve().parents[1] / "docs" / "config.md"
    assert path.read_text() == _config_doc.markdown(), (
        "docs/config.md is stale: python docs/make_config.py"
    )
    for f in _config_doc.fields():
        assert f"## `{f.name}`" in path.read_text(), f.name
