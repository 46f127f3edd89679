"""Settings from the environment: documented defaults, and a named error for every bad value."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from services.runtime.paths import ROOT, SCENARIOS, WIRING
from services.runtime.settings import Settings, SettingsError, from_env


def test_defaults():
    settings = from_env({})
    assert settings == Settings()
    assert settings.agent == "a1"
    assert settings.scenario == "grip"
    assert settings.pacing == "realtime"
    assert settings.seed == 0
    assert settings.ticks == 20_000
    assert settings.recording == ""
    assert settings.zenoh_config == ""
    assert settings.zenoh_port == 7447
    assert settings.cpus == (0, 1)
    assert settings.rate == 1.0
    assert settings.log_level == "INFO"
    assert settings.mind == ""
    assert settings.mind_path() == WIRING
    assert settings.scenario_file() == SCENARIOS / "grip.toml"
    assert settings.recording_path() == ROOT / "recordings" / "grip.mcap"


def test_blank_values_mean_defaults():
    blank = {
        name: "  "
        for name in (
            "LIDA_AGENT", "LIDA_SCENARIO", "LIDA_PACING", "LIDA_SEED", "LIDA_TICKS", "LIDA_RATE", "LIDA_CPUS",
            "ZENOH_CONFIG", "LIDA_MIND", "LIDA_LOG_LEVEL", "LIDA_ZENOH_PORT", "LIDA_RECORDING",
        )
    }
    assert from_env(blank) == Settings()


def test_good_values(tmp_path):
    config = tmp_path / "zenoh.json5"
    config.write_text("{}")
    mind = tmp_path / "mind.toml"
    mind.write_text("")
    settings = from_env(
        {
            "LIDA_AGENT": "robot_2-b",
            "LIDA_PACING": "lockstep",
            "LIDA_SEED": "42",
            "LIDA_TICKS": "1000",
            "LIDA_RATE": "2.5",
            "LIDA_CPUS": "1, 3",
            "ZENOH_CONFIG": str(config),
            "LIDA_MIND": str(mind),
            "LIDA_LOG_LEVEL": "debug",
            "LIDA_ZENOH_PORT": "9000",
            "LIDA_RECORDING": "/tmp/x.mcap",
        }
    )
    assert settings.agent == "robot_2-b"
    assert settings.pacing == "lockstep"
    assert (settings.seed, settings.ticks, settings.rate) == (42, 1000, 2.5)
    assert settings.cpus == (1, 3)
    assert settings.zenoh_config == str(config)
    assert settings.mind_path() == mind
    assert settings.log_level == "DEBUG"
    assert settings.zenoh_port == 9000
    assert str(settings.recording_path()) == "/tmp/x.mcap"


def test_key_and_prefix():
    settings = from_env({"LIDA_AGENT": "b7"})
    assert settings.prefix == "lida/b7"
    assert settings.key("sms", "motor") == "lida/b7/sms/motor"
    assert settings.key("sim", "watermark") == "lida/b7/sim/watermark"
    assert Settings().key("tick", "out") == "lida/a1/tick/out"


def test_relative_recording_is_taken_from_the_checkout():
    assert from_env({"LIDA_RECORDING": "out/r.mcap"}).recording_path() == ROOT / "out" / "r.mcap"


def test_the_store_is_per_agent_unless_set():
    assert from_env({"LIDA_AGENT": "b7"}).store_path() == ROOT / "var" / "b7"
    assert from_env({"LIDA_STORE": "/tmp/smm"}).store_path() == Path("/tmp/smm")


BAD = [
    ("LIDA_AGENT", "a/b", "one key segment"),
    ("LIDA_AGENT", "a*", "one key segment"),
    ("LIDA_AGENT", "a b", "one key segment"),
    ("LIDA_SCENARIO", "no_such_scenario", "expected one of grip"),
    ("LIDA_PACING", "fast", "expected one of realtime, lockstep"),
    ("LIDA_SEED", "-1", "expected an integer >= 0"),
    ("LIDA_SEED", "1.5", "expected an integer >= 0"),
    ("LIDA_SEED", "seven", "expected an integer >= 0"),
    ("LIDA_TICKS", "-5", "expected an integer >= 0"),
    ("LIDA_TICKS", "lots", "expected an integer >= 0"),
    ("LIDA_RATE", "0", "expected a number > 0"),
    ("LIDA_RATE", "-2", "expected a number > 0"),
    ("LIDA_RATE", "nan", "expected a number > 0"),
    ("LIDA_RATE", "quick", "expected a number > 0"),
    ("LIDA_CPUS", "a,b", "expected CPU numbers separated by commas"),
    ("LIDA_CPUS", "0,,1", "expected CPU numbers separated by commas"),
    ("LIDA_CPUS", "-1", "expected CPU numbers separated by commas"),
    ("ZENOH_CONFIG", "/no/such/zenoh.json5", "expected the path of a json5 Zenoh config file"),
    ("LIDA_MIND", "/no/such/mind.toml", "expected the path of a wiring file"),
    ("LIDA_LOG_LEVEL", "verbose", "expected DEBUG, INFO, WARNING or ERROR"),
    ("LIDA_ZENOH_PORT", "80", "expected an integer >= 1024"),
    ("LIDA_ZENOH_PORT", "port", "expected an integer >= 1024"),
]


@pytest.mark.parametrize(("name", "value", "expected"), BAD, ids=[f"{n}={v}" for n, v, _ in BAD])
def test_bad_value_names_the_variable_and_what_was_expected(name, value, expected):
    with pytest.raises(SettingsError) as info:
        from_env({name: value})
    message = str(info.value)
    assert message.startswith(f"{name}="), message
    assert value.upper() in message.upper()  # the offending value is quoted back (the log level upper-cased)
    assert expected in message, message


def test_directory_is_not_a_mind_or_zenoh_file(tmp_path):
    with pytest.raises(SettingsError, match=r"^LIDA_MIND="):
        from_env({"LIDA_MIND": str(tmp_path)})
    with pytest.raises(SettingsError, match=r"^ZENOH_CONFIG="):
        from_env({"ZENOH_CONFIG": str(tmp_path)})


def test_unknown_scenario_lists_the_known_ones():
    with pytest.raises(SettingsError) as info:
        from_env({"LIDA_SCENARIO": "nope"})
    known = sorted(p.stem for p in SCENARIOS.glob("*.toml"))
    assert re.search(r"expected one of (.*) \(files in ", str(info.value)).group(1) == ", ".join(known)


def test_settings_error_is_a_value_error():
    assert issubclass(SettingsError, ValueError)


def test_zenoh_port_above_65535_is_rejected():
    with pytest.raises(SettingsError, match=r"^LIDA_ZENOH_PORT="):
        from_env({"LIDA_ZENOH_PORT": "99999"})


def test_settings_written_back_as_an_environment_read_back_the_same(tmp_path):

    declared = tmp_path / "mine.toml"
    declared.write_text('extends = "grip"\n')
    given = Settings(agent="x-1", scenario=str(declared), pacing="lockstep", seed=3, ticks=5,
                     recording=str(tmp_path / "r.mcap"), store=str(tmp_path / "s"), zenoh_port=9000, cpus=(1,),
                     rate=2.5, log_level="WARNING")
    assert from_env(given.to_env()) == given
    assert from_env(Settings().to_env()) == Settings() == from_env({})


def test_a_launcher_hands_a_mind_its_settings_and_none_of_the_callers():
    from lida.launch import mind_env

    env = mind_env(Settings(agent="b"), {"LIDA_SEED": "7", "ZENOH_CONFIG": "/nowhere.json5", "HOME": "/h"})
    assert env["LIDA_AGENT"] == "b" and env["LIDA_SEED"] == "0" and "ZENOH_CONFIG" not in env and env["HOME"] == "/h"
