"""Policies (HEPi and baselines), the Gaussian head and the DeepSets critic."""

from hepi.nn.factory import POLICIES, make_critic, make_policy

__all__ = ["POLICIES", "make_critic", "make_policy"]
