"""Octopus's buildings as Gymnasium environments.

``gymnasium.make("octopus/Office-v0")`` gives the calibrated OCTOPUS office
co-simulated with EnergyPlus, through the same Rust code as ``octopus run``:
the model mapping, the controllable copy, the BCVTB server, the EnergyPlus
runner, the observation, the reward and the metrics. See ``OctopusEnv``.
"""

import gymnasium

from octopus_gym._core import OctopusError, rule_names
from octopus_gym.env import OctopusEnv, checkpoint_settings

__all__ = ["OctopusEnv", "OctopusError", "checkpoint_settings", "rule_names"]

gymnasium.register(id="octopus/Office-v0", entry_point="octopus_gym.env:OctopusEnv")
