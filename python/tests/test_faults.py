"""What goes wrong: bad input gets an exception with the command line's text,
and nothing is left running, whatever ends the episode: over either
transport, a spawned ``energyplus`` over BCVTB or the API's worker process."""

import os
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

from conftest import ROOT, energyplus_processes
from octopus_gym import OctopusEnv, OctopusError

ONE_DAY = "1/9-1/9"


def cli_error(octopus, *args):
    done = subprocess.run([str(octopus), *args], capture_output=True, text=True, cwd=ROOT)
    assert done.returncode != 0
    return done.stderr.strip().splitlines()[-1].removeprefix("octopus: error: ")


def wait_until_gone(under, seconds=10.0):
    deadline = time.monotonic() + seconds
    while energyplus_processes(under) and time.monotonic() < deadline:
        time.sleep(0.05)
    return energyplus_processes(under)


@pytest.mark.parametrize("transport", ["bcvtb", "api"])
def test_energyplus_killed_mid_episode_fails_the_step_and_the_next_reset_works(transport):
    env = OctopusEnv(period=ONE_DAY, transport=transport)
    try:
        env.reset(seed=0)
        for _ in range(10):
            env.step(env.action_space.sample())
        (victim,) = energyplus_processes(env.episode_dir)
        os.kill(int(victim.split(":")[0]), signal.SIGKILL)
        killed = time.monotonic()
        # Seen at the next exchange (BCVTB's socket closes; the API's
        # worker is watched while it is waited for), not at the read
        # timeout a minute later.
        with pytest.raises(OctopusError, match="EnergyPlus") as error:
            for _ in range(96):
                env.step(env.action_space.sample())
        assert time.monotonic() - killed < 5.0, error.value
        assert "within" not in str(error.value), f"a timeout, not the death: {error.value}"
        with pytest.raises(OctopusError, match="call reset"):
            env.step(env.action_space.sample())
        env.reset()
        _, _, _, truncated, _ = env.step(env.action_space.sample())
        assert not truncated
    finally:
        env.close()


@pytest.mark.parametrize("transport", ["bcvtb", "api"])
def test_close_twice_is_harmless_and_ends_energyplus_and_the_folders(transport):
    env = OctopusEnv(period=ONE_DAY, transport=transport)
    env.reset()
    env.step(env.action_space.sample())
    workdir = env.workdir
    assert energyplus_processes(workdir)
    started = time.monotonic()
    env.close()
    env.close()
    assert time.monotonic() - started < 10, "closing mid-episode ends the simulation at once"
    assert energyplus_processes(workdir) == []
    assert not os.path.exists(workdir), "the run folders are removed unless keep_output"


@pytest.mark.parametrize("transport", ["bcvtb", "api"])
def test_an_env_dropped_mid_episode_leaves_no_energyplus_and_no_folders(transport):
    import gc

    env = OctopusEnv(period=ONE_DAY, transport=transport)
    env.reset()
    env.step(env.action_space.sample())
    workdir = env.workdir
    assert energyplus_processes(workdir)
    del env
    gc.collect()
    assert wait_until_gone(workdir) == []
    assert not os.path.exists(workdir)


def test_keep_output_keeps_the_episodes_folder_with_the_run_reports(tmp_path):
    env = OctopusEnv(period=ONE_DAY, workdir=tmp_path, keep_output=True)
    try:
        env.reset()
        while not env.step(env.action_space.sample())[3]:
            pass
    finally:
        env.close()
    episode = tmp_path / "episode-0001"
    assert (episode / "summary.json").is_file() and (episode / "steps.csv").is_file()
    assert (episode / "eplusout.err").is_file()


# The driver puts Python's own Ctrl-C handler back: a process started in
# the background by a shell without job control (`cmd &` in a script, as
# some CI runners and `nohup` users do) inherits SIGINT ignored, and Python
# then never raises KeyboardInterrupt.
DRIVER = textwrap.dedent(
    """
    import signal, sys
    signal.signal(signal.SIGINT, signal.default_int_handler)
    from octopus_gym import OctopusEnv
    env = OctopusEnv(period="january", transport=sys.argv[1])
    env.reset()
    print(env.workdir, flush=True)
    while True:
        if env.step(env.action_space.sample())[3]:
            env.reset()
    """
)


@pytest.mark.parametrize("how", [signal.SIGINT, signal.SIGKILL], ids=["keyboard-interrupt", "killed"])
@pytest.mark.parametrize("transport", ["bcvtb", "api"])
def test_a_python_interrupted_or_killed_while_energyplus_hangs_leaves_no_energyplus(how, transport):
    """EnergyPlus (over the API, its worker process) is stopped first, so
    that it neither answers the step nor notices its peer is gone: Ctrl-C
    must still end the step within 2 s, and a killed Python must still take
    its EnergyPlus with it."""
    driver = subprocess.Popen(
        [sys.executable, "-c", DRIVER, transport], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    workdir = driver.stdout.readline().strip()
    assert workdir, driver.stderr.read()
    time.sleep(0.3)
    running = energyplus_processes(workdir)
    assert running, "EnergyPlus runs while the driver steps"
    os.kill(int(running[0].split(":")[0]), signal.SIGSTOP)
    time.sleep(0.2)
    driver.send_signal(how)
    signalled = time.monotonic()
    try:
        _, stderr = driver.communicate(timeout=30)
        ended = time.monotonic() - signalled
    finally:
        # A driver that did not end must not leave its stopped EnergyPlus
        # to the tests after this one.
        if driver.poll() is None:
            driver.kill()
            for process in energyplus_processes(workdir):
                os.kill(int(process.split(":")[0]), signal.SIGKILL)
    if how == signal.SIGINT:
        assert "KeyboardInterrupt" in stderr, stderr
    assert ended < 2.0, f"{transport}: Python ended {ended:.1f} s after the signal"
    assert wait_until_gone(workdir, seconds=2.0) == []


def test_a_wrong_action_raises_and_the_episode_goes_on():
    env = OctopusEnv(period=ONE_DAY)
    continuous = OctopusEnv(period=ONE_DAY, action_space="continuous")
    try:
        env.reset()
        with pytest.raises(ValueError, match=r"shape \(1, 4\)"):
            env.step(np.zeros((1, 4)))
        with pytest.raises(ValueError, match="3 values; this environment's discrete space takes 4"):
            env.step([0, 0, 0])
        with pytest.raises(ValueError, match="hvac = 66 is not a level index from 0 to 65"):
            env.step([66, 0, 0, 0])
        with pytest.raises(ValueError, match="lighting = 1.5 is not a level index"):
            env.step([0, 1.5, 0, 0])
        continuous.reset()
        with pytest.raises(ValueError, match=r"dimming = 2 is outside \[0, 1\]"):
            continuous.step([21.0, 24.0, 2.0, 180.0, 0.0])
        _, _, _, truncated, info = env.step([20, 0, 32, 0])
        assert not truncated and info["time"] == 900.0, "the episode goes on after a refused action"
    finally:
        env.close()
        continuous.close()


def test_a_step_before_reset_or_after_the_end_raises():
    env = OctopusEnv(period=ONE_DAY)
    try:
        with pytest.raises(OctopusError, match="call reset"):
            env.step([0, 0, 0, 0])
        env.reset()
        while not env.step(env.action_space.sample())[3]:
            pass
        with pytest.raises(OctopusError, match="the episode has ended"):
            env.step([0, 0, 0, 0])
        assert energyplus_processes(env.workdir) == []
    finally:
        env.close()


def test_a_misspelt_model_or_a_missing_energyplus_raise_the_command_lines_text(octopus, tmp_path):
    model = ROOT / "energyplus_models" / "octopus_office" / "octopus_ofice.toml"
    with pytest.raises(OctopusError) as raised:
        OctopusEnv(model=model)
    assert str(raised.value) == cli_error(octopus, "run", "--model", str(model))
    missing = tmp_path / "no-energyplus"
    with pytest.raises(OctopusError) as raised:
        OctopusEnv(energyplus=missing)
    assert str(raised.value) == cli_error(octopus, "run", "--energyplus", str(missing))
    with pytest.raises(OctopusError, match="unknown weather"):
        OctopusEnv(weather="chicgo")
    with pytest.raises(ValueError, match="unknown field `weight`"):
        OctopusEnv(reward={"weight": [1, 1, 1, 1]})
    with pytest.raises(OctopusError, match="unknown state item \"pmw\""):
        OctopusEnv(state=["pmw"])


@pytest.mark.parametrize(
    "rules, reason",
    [
        ({"daylight_floor_lux": -1.0}, "daylight_floor_lux must be an illuminance in lux, not -1"),
        (
            {"window_lockout_heating_margin_k": 1.0},
            "window_lockout_heating_margin_k is a condition of the lockout: set window_lockout_c too",
        ),
    ],
)
def test_the_env_refuses_the_rules_train_refuses_with_the_same_text(octopus, tmp_path, rules, reason):
    """Guards one check for both: the env accepted both of these while train refused them."""
    config = tmp_path / "train.toml"
    config.write_text("[training]\n" + "".join(f"{name} = {value}\n" for name, value in rules.items()))
    train = subprocess.run(
        [str(octopus), "train", "--agent", "bdq", "--episodes", "1", "--config", str(config), "--out", str(tmp_path / "run")],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert train.returncode != 0 and reason in train.stderr, train.stderr
    with pytest.raises(ValueError) as raised:
        OctopusEnv(rules=rules)
    assert reason in str(raised.value)


@pytest.mark.parametrize("transport", ["bcvtb", "api"])
def test_an_energyplus_that_fails_on_its_input_quotes_its_severe_and_fatal_lines(tmp_path, transport):
    idf = (ROOT / "tests" / "models" / "lab.idf").read_text()
    (tmp_path / "lab.idf").write_text(idf.replace("ZoneControl:Thermostat,", "ZoneControl:Thermostatt,", 1))
    (tmp_path / "lab.toml").write_text((ROOT / "tests" / "models" / "lab.toml").read_text())
    env = OctopusEnv(model=tmp_path / "lab.toml", period=ONE_DAY, action_space="continuous", transport=transport)
    try:
        with pytest.raises(OctopusError) as raised:
            env.reset()
        text = str(raised.value)
        assert "** Severe  **" in text and "ZoneControl:Thermostatt" in text, text
        assert "**  Fatal  **" in text, text
        assert energyplus_processes(env.workdir) == []
    finally:
        env.close()
