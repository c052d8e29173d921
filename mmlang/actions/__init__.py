"""The four scripted actions of the study; add one by subclassing ``Action`` in a new file
and importing it here."""

from mmlang.actions.base import Action, Outcome, Target, Waypoint, action_for
from mmlang.actions.grasp import PickUp, PutDown
from mmlang.actions.push import PushLeft, PushRight

__all__ = ["Action", "Outcome", "PickUp", "PushLeft", "PushRight", "PutDown", "Target", "Waypoint", "action_for"]
