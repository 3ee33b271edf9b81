"""Learners: the SVM boundary per cup position (§V), the PDM over boundaries (§VI-A), the pose SVM."""
