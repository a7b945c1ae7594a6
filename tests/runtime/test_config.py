"""Config: defaults < file < env < CLI, and one clear line for anything wrong."""

from __future__ import annotations

from dataclasses import dataclass, field

import pytest

from deixis_runtime.config import ConfigError, ServiceConfig, load_config, parser_for, replace


@dataclass(frozen=True)
class DemoConfig(ServiceConfig):
    rate_hz: float = field(default=30.0, metadata={"help": "loop rate"})
    names: tuple[str, ...] = field(default=("ball",), metadata={"help": "objects"})
    record_path: str | None = field(default=None, metadata={"help": "where to record"})
    lockstep: bool = field(default=False, metadata={"help": "lock-step clock"})

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.rate_hz <= 0:
            raise ValueError(f"rate_hz must be > 0, got {self.rate_hz}")


def load(argv=(), env=None):
    return load_config(DemoConfig, list(argv), "demo", env=env or {})


def test_defaults():
    cfg = load()
    assert cfg.rate_hz == 30.0 and cfg.bus.mode == "client" and cfg.bus.connect == ("tcp/127.0.0.1:7447",)


def test_precedence_file_env_cli(tmp_path):
    f = tmp_path / "deixis.toml"
    f.write_text('[bus]\nprefix = "lab"\n[demo]\nrate_hz = 10\nnames = ["ball", "cup"]\n[robot_sim]\nrate_hz = 99\n')
    cfg = load(["--config", str(f)])
    assert (cfg.rate_hz, cfg.names, cfg.bus.prefix) == (10.0, ("ball", "cup"), "lab")
    cfg = load(["--config", str(f)], env={"DEIXIS_DEMO_RATE_HZ": "20", "DEIXIS_BUS_MODE": "peer"})
    assert (cfg.rate_hz, cfg.bus.mode) == (20.0, "peer")
    cfg = load(["--config", str(f), "--rate-hz", "5", "--lockstep", "true", "--bus.connect", "tcp/a:1,tcp/b:2"],
               env={"DEIXIS_DEMO_RATE_HZ": "20"})
    assert (cfg.rate_hz, cfg.lockstep, cfg.bus.connect) == (5.0, True, ("tcp/a:1", "tcp/b:2"))


@pytest.mark.parametrize("argv,env,needle", [
    (["--rate-hz", "fast"], {}, "--rate-hz: not a number: 'fast'"),
    (["--rate-hz", "-1"], {}, "--rate-hz: rate_hz must be > 0"),
    (["--bus.mode", "banana"], {}, "--bus.mode: mode must be one of peer, client, router"),
    (["--bus.connect", "localhost"], {}, "--bus.connect: connect/listen: endpoint 'localhost'"),
    (["--lockstep", "maybe"], {}, "--lockstep: not a boolean"),
    ([], {"DEIXIS_DEMO_RATE_HZ": "x"}, "env DEIXIS_DEMO_RATE_HZ"),
    ([], {"DEIXIS_BUS_LEASE_MS": "1.5"}, "env DEIXIS_BUS_LEASE_MS: not an integer"),
])
def test_bad_values_name_where_and_what(argv, env, needle):
    with pytest.raises(ConfigError) as info:
        load(argv, env)
    assert needle in str(info.value) and "\n" not in str(info.value)


def test_bad_file(tmp_path):
    f = tmp_path / "c.toml"
    f.write_text("rate_hz = 3\nrat_hz = 4\n")
    with pytest.raises(ConfigError, match=r"c.toml: unknown key 'rat_hz'"):
        load(["--config", str(f)])
    f.write_text("rate_hz = = 3\n")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load(["--config", str(f)])
    f.write_text('rate_hz = "x"\n')
    with pytest.raises(ConfigError, match=r"c\.toml: rate_hz"):
        load(["--config", str(f)])
    with pytest.raises(ConfigError, match="not found"):
        load(["--config", str(tmp_path / "missing.toml")])


def test_help_lists_every_setting():
    text = parser_for(DemoConfig, "demo").format_help()
    for flag in ("--rate-hz", "--names", "--record-path", "--bus.mode", "--bus.connect", "--log-level"):
        assert flag in text
    assert "loop rate (default: 30.0)" in text


def test_replace():
    cfg = replace(DemoConfig(), rate_hz=3, **{"bus.prefix": "x"})
    assert cfg.rate_hz == 3 and cfg.bus.prefix == "x"
    with pytest.raises(ConfigError, match="unknown setting"):
        replace(cfg, nope=1)


def test_a_shared_file_gives_each_service_its_own_table_and_the_bus(tmp_path):
    """One deixis.toml for `deixis up`: [bus] for all, [viewer] only for the viewer (was: read by everyone)."""
    f = tmp_path / "deixis.toml"
    f.write_text('[bus]\nprefix = "lab"\nsecure = true\n[viewer]\ngrpc_port = 1\n[demo]\nrate_hz = 7\n'
                 '[demo.bus]\nlease_ms = 500\n')
    cfg = load(["--config", str(f)])
    assert (cfg.rate_hz, cfg.bus.prefix, cfg.bus.secure, cfg.bus.lease_ms) == (7.0, "lab", True, 500)
    f.write_text('[bus]\nprefix = "lab"\n[viewer]\ngrpc_port = 1\n')  # no table of its own: defaults + [bus]
    cfg = load(["--config", str(f)])
    assert (cfg.rate_hz, cfg.bus.prefix) == (30.0, "lab")
    f.write_text('[demo]\nrate_hzz = 7\n')  # its own table is still checked key by key
    with pytest.raises(ConfigError, match="unknown key 'rate_hzz'"):
        load(["--config", str(f)])


def test_a_table_that_names_no_service_is_an_error_not_ignored(tmp_path):
    """A misspelled table once ran the defaults without a word; now it is one line naming it and the known ones."""
    f = tmp_path / "deixis.toml"
    f.write_text('[dmeo]\nrate_hz = 7\n')
    with pytest.raises(ConfigError, match=r"deixis.toml: unknown table \[dmeo\]; did you mean \[demo\]\? "
                                          r"\(known: \[bus\], \[camera\], .*\[demo\], "):
        load(["--config", str(f)])
    f.write_text('[demo]\nrate_hz = 7\n[demo.bus]\nleese_ms = 1\n')
    with pytest.raises(ConfigError, match=r"unknown key 'bus.leese_ms' in \[demo.bus\]; did you mean 'bus.lease_ms'"):
        load(["--config", str(f)])
