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
from envs.grasping.pointcloud_vgn import VgnGenerator
from envs.grasping.superquadric import SuperquadricGenerator
from envs.grasping.true_pose import TruePoseGenerator

register_generator(TruePoseGenerator.name, TruePoseGenerator)
register_generator(SuperquadricGenerator.name, SuperquadricGenerator)
register_generator(VgnGenerator.name, VgnGenerator)

__all__ = [
    "GraspGenerator",
    "GraspProposal",
    "GraspScene",
    "NoGraspFound",
    "SuperquadricGenerator",
    "TruePoseGenerator",
    "VgnGenerator",
    "available_generators",
    "make_generator",
    "register_generator",
]
