"""Evaluation of policies in the MuJoCo env: the protocols (protocols) that training.evaluate runs."""
