"""The robot, table and cup models and the scenarios (package ``arplace``), installed as ``arplace_drake.models``."""
