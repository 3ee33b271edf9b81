"""Tasks: what is grasped, how, and from what (the object, its grasp set, the furniture, the obstacles).

A task is data, as a robot is: a YAML file (:class:`TaskDescription`) naming model files;
:func:`load_task` checks it against its models and measures what every stage needs
(:class:`Task`). The paper's cup on the table with the side grasp is the built-in task ``cup``;
``models/tasks/`` holds it and the other built-ins.
"""

from arplace_drake.task.description import GraspFamily, GraspPose, Obstacle, TaskDescription, grasp_set
from arplace_drake.task.loaded import BUILTIN_TASKS, TASKS_VARIABLE, Task, load_task

__all__ = [
    "BUILTIN_TASKS",
    "TASKS_VARIABLE",
    "GraspFamily",
    "GraspPose",
    "Obstacle",
    "Task",
    "TaskDescription",
    "grasp_set",
    "load_task",
]
