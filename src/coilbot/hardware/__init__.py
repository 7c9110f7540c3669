"""Coil electronics and vision: protocol, board maps, driver, virtual board, camera, tracker.

Import the submodules directly (``from coilbot.hardware.board import CoilBoard``);
this package imports nothing heavy (OpenCV is loaded only by the camera and
tracker modules).
"""
