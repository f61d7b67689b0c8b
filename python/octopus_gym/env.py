"""``OctopusEnv``: a Gymnasium environment over Octopus's Rust core.

Each episode is one EnergyPlus run of the model over the run period,
co-simulated over BCVTB as ``octopus run`` does it; a step is one 15-minute
zone time step. The action given at a step applies from that step's
exchange on, as in every Octopus run, and the reward is the OCTOPUS reward
of the step that follows (``[reward]``'s weights, scales and penalties).
"""

from __future__ import annotations

import atexit
import json
import os
import weakref
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from octopus_gym import _core

# Training episodes' weather seeds stay below the held-out ones
# (octopus_env::config::HELD_OUT_SEEDS_FROM), as `octopus train`'s do.
HELD_OUT_SEEDS_FROM = 1_000_000

_RESET_OPTIONS = ("weather", "period", "weather_seed", "warm_up")

# Every environment still open when Python exits is closed, so that no
# EnergyPlus outlives it (a killed Python's EnergyPlus is killed by the
# kernel: the core spawns it with a parent-death signal).
_open_envs: "weakref.WeakSet[OctopusEnv]" = weakref.WeakSet()


@atexit.register
def _close_all() -> None:
    for env in list(_open_envs):
        env.close()


def _path(value: Any) -> Any:
    return os.fspath(value) if isinstance(value, os.PathLike) else value


class OctopusEnv(gymnasium.Env):
    """A building co-simulated with EnergyPlus, one zone time step a step.

    Args:
        model: a model description (TOML); the bundled OCTOPUS office by default.
        weather: a bundled weather name (``chicago``, ``merced``, ``tucson``) or an EPW path.
        period: a month (``january``) or ``M/D-M/D``; the IDF's run period by default.
        state: the state items by name; the paper's fifteen by default.
        history: earlier steps in the observation, besides the current one.
        levels: levels per branch (hvac, lighting, blind, window) of the discrete space;
            the paper's 66, 33, 33, 33 by default.
        reward: ``[reward]``'s settings as a dict (``weights``, ``scale``,
            ``violation_penalty``, ``pmv``, ``illuminance_lux``, ``co2_ppm``).
        weather_variation: ``[training.weather_variation]`` as a dict (``{}`` for its
            defaults), or None to run the weather file as it is. Each reset then draws the
            episode's weather seed from the environment's seeded generator.
        seed: the seed of the first reset that names none.
        energyplus: an EnergyPlus binary; found as ``octopus run`` finds it by default.
        workdir: where the episodes' folders go; a fresh temporary folder by default.
        action_space: ``"discrete"`` (``MultiDiscrete``: one level index per branch) or
            ``"continuous"`` (``Box``: one value per actuator, in physical units; a heating
            setpoint less than 0.1 K below the cooling setpoint, which EnergyPlus refuses,
            moves with it to their midpoint, 0.1 K apart).
        keep_output: keep the episodes' folders (EnergyPlus's output, the table row and
            the per-step CSV) instead of removing them.
        normalized_observation: observations as the Octopus agents see them, each item
            min-max normalised to [0, 1], instead of in physical units.
        rules: the rules the Octopus agents act under, as ``[training.rules]`` writes
            them, e.g. ``{"lights_shutoff": True, "window": {"lockout_c": 15.0}}``
            (``octopus_gym.rule_names()`` lists them, from the core; the flat names of
            older files read too); applied to every action, and checked as ``octopus
            train`` checks them (a ``ValueError`` names what cannot hold).
        window_range: the discrete window branch's opening range.
        transport: how EnergyPlus runs, as ``octopus --transport``: ``"auto"`` (default:
            through ``libenergyplusapi`` in a worker process, where the EnergyPlus found
            has it), ``"api"``, or ``"bcvtb"`` (a spawned ``energyplus`` over the BCVTB
            socket).
    """

    metadata = {"render_modes": []}

    def __init__(
        self,
        model: str | os.PathLike | None = None,
        weather: str | os.PathLike | None = None,
        period: str | None = None,
        state: list[str] | None = None,
        history: int = 0,
        levels: list[int] | None = None,
        reward: dict | None = None,
        weather_variation: dict | None = None,
        seed: int | None = None,
        energyplus: str | os.PathLike | None = None,
        workdir: str | os.PathLike | None = None,
        action_space: str = "discrete",
        keep_output: bool = False,
        normalized_observation: bool = False,
        rules: dict | None = None,
        window_range: list[float] | None = None,
        render_mode: str | None = None,
        transport: str = "auto",
    ):
        if action_space not in ("discrete", "continuous"):
            raise ValueError(f"action_space must be 'discrete' or 'continuous', not {action_space!r}")
        if transport not in ("auto", "api", "bcvtb"):
            raise ValueError(f"transport must be 'auto', 'api' or 'bcvtb', not {transport!r}")
        if render_mode is not None:
            raise ValueError(f"OctopusEnv renders nothing (render_mode {render_mode!r})")
        self.render_mode = None
        settings = {
            "model": _path(model),
            "weather": _path(weather),
            "period": period,
            "state": list(state) if state is not None else None,
            "history": int(history),
            "levels": [int(n) for n in levels] if levels is not None else None,
            "reward": dict(reward or {}),
            "weather_variation": dict(weather_variation) if weather_variation is not None else None,
            "energyplus": _path(energyplus),
            "workdir": _path(workdir),
            "action_space": action_space,
            "keep_output": bool(keep_output),
            "normalized_observation": bool(normalized_observation),
            "rules": dict(rules or {}),
            "window_range": list(window_range) if window_range is not None else None,
            "transport": transport,
        }
        self._core = _core.Core(json.dumps({k: v for k, v in settings.items() if v is not None}))
        _open_envs.add(self)
        self._varied = weather_variation is not None
        self._first_seed = seed
        described = self._core.spaces()
        self.state_names: list[str] = described["state_names"]
        self.action_names: list[str] = described["action_names"]
        self.branch_names: list[str] = described["branch_names"]
        self.observation_space = spaces.Box(
            low=np.asarray(described["observation_low"], dtype=np.float32),
            high=np.asarray(described["observation_high"], dtype=np.float32),
            dtype=np.float32,
        )
        if action_space == "discrete":
            self.action_space = spaces.MultiDiscrete(np.asarray(described["branch_sizes"], dtype=np.int64))
        else:
            # float64, so that a physical value (21.111 °C) reaches EnergyPlus as given.
            self.action_space = spaces.Box(
                low=np.asarray(described["action_low"], dtype=np.float64),
                high=np.asarray(described["action_high"], dtype=np.float64),
                dtype=np.float64,
            )

    @property
    def workdir(self) -> str:
        """The folder the episodes' folders go to."""
        return self._core.workdir

    @property
    def episode_dir(self) -> str | None:
        """The running episode's folder, if any."""
        return self._core.episode_dir

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Starts a fresh EnergyPlus episode; ``options`` may set ``weather``, ``period``,
        ``weather_seed`` and ``warm_up`` (one value per actuator during EnergyPlus's
        warm-up, as a continuous action; the model's initial values by default)."""
        if seed is None and self._first_seed is not None:
            seed = self._first_seed
        self._first_seed = None
        super().reset(seed=seed)
        options = dict(options or {})
        unknown = sorted(set(options) - set(_RESET_OPTIONS))
        if unknown:
            raise ValueError(f"unknown reset options {unknown} (known: {', '.join(_RESET_OPTIONS)})")
        if self._varied and options.get("weather_seed") is None:
            options["weather_seed"] = int(self.np_random.integers(0, HELD_OUT_SEEDS_FROM))
        if options.get("warm_up") is not None:
            options["warm_up"] = [float(v) for v in np.asarray(options["warm_up"], dtype=np.float64).ravel()]
        if "weather" in options:
            options["weather"] = _path(options["weather"])
        return self._core.reset(json.dumps(options))

    def step(self, action):
        action = np.asarray(action)
        if action.ndim != 1:
            raise ValueError(
                f"the action has shape {action.shape}; this environment's space takes {self.action_space.shape}"
            )
        observation, reward, truncated, info = self._core.step(action.astype(np.float64).tolist())
        # The run period's end is a truncation: the building goes on.
        return observation, float(reward), False, bool(truncated), info

    def close(self):
        """Ends EnergyPlus cleanly and removes the run folders unless kept; harmless twice."""
        core = getattr(self, "_core", None)
        if core is not None:
            core.close()

    def __del__(self):
        self.close()


def checkpoint_settings(checkpoint: str | os.PathLike) -> dict[str, Any]:
    """The environment's settings that an Octopus checkpoint acts in: its state items
    and history, normalised as its encoder does, its levels, window range and the rules
    it trained under. ``OctopusEnv(**checkpoint_settings(DIR))`` then takes the actions
    of its greedy network (``octopus export``) unchanged."""
    with open(os.path.join(os.fspath(checkpoint), "state.json"), encoding="utf-8") as file:
        state = json.load(file)
    if state.get("branches") != ["hvac", "lighting", "blind", "window"]:
        raise ValueError(
            f"{checkpoint}: the environment's discrete space has all four branches; this agent has "
            f"{state.get('branches')} (run it with `octopus eval` instead)"
        )
    return {
        "state": state["state_items"],
        "history": state["history"],
        "levels": state["levels"],
        "window_range": state["window_range"],
        "normalized_observation": True,
        "action_space": "discrete",
        "rules": json.loads(_core.checkpoint_rules(json.dumps(state))),
    }
