"""arplace-drake: a mobile manipulator learns where to stand to grasp (Stulp et al., Humanoids 2009)."""
