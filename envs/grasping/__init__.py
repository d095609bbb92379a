"""Grasp pose generators behind one interface; ``make_generator(name)`` builds one from the registry."""

from envs.grasping.base import (
    GraspGenerator,
    GraspProposal,
    GraspScene,
    NoGraspFound,
    available_generators,
    make_generator,
    register_generator,
)
from envs.grasping.superquadric import SuperquadricGenerator
from envs.grasping.true_pose import TruePoseGenerator

register_generator(TruePoseGenerator.name, TruePoseGenerator)
register_generator(SuperquadricGenerator.name, SuperquadricGenerator)

__all__ = [
    "GraspGenerator",
    "GraspProposal",
    "GraspScene",
    "NoGraspFound",
    "SuperquadricGenerator",
    "TruePoseGenerator",
    "available_generators",
    "make_generator",
    "register_generator",
]
