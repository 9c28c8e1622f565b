"""ROS-free core of Streaming Flow Policy: flows, loss, integrator, networks, checkpoints."""
from sfp_ros.core.conditional_flow import (FlowSample, StabilizingConditionalFlow,
                                           StabilizingFlowConfig)
from sfp_ros.core.integrator import IntegratorConfig, StreamingIntegrator
from sfp_ros.core.latent_flow import LatentConditionalFlow, LatentFlowConfig
from sfp_ros.core.loss import cfm_loss
from sfp_ros.core.networks import VelocityMLP, VelocityNetConfig
from sfp_ros.core.normalizer import MinMaxNormalizer
from sfp_ros.core.trajectory import PiecewiseLinearTrajectory

__all__ = [
    "FlowSample",
    "IntegratorConfig",
    "LatentConditionalFlow",
    "LatentFlowConfig",
    "MinMaxNormalizer",
    "PiecewiseLinearTrajectory",
    "StabilizingConditionalFlow",
    "StabilizingFlowConfig",
    "StreamingIntegrator",
    "VelocityMLP",
    "VelocityNetConfig",
    "cfm_loss",
]
