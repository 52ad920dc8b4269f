"""Networks for pixels and state: encoders, Q-networks, actors and critics (plain torch modules)."""
from marl_arm.models.encoders import ENCODERS, make_encoder, parameter_count, parameter_megabytes
from marl_arm.models.networks import JointNetwork, SingleNetwork

__all__ = ["ENCODERS", "JointNetwork", "SingleNetwork", "make_encoder", "parameter_count",
           "parameter_megabytes"]
