"""Runnable examples of composing the Drake pieces (``python -m paloco_drake.examples.NAME``)."""
