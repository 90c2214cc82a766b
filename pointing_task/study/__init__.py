"""The perceptual study (paper §VR perceptual test) in the browser: stimuli export, a FastAPI server with
SQLite storage and a three.js page (desktop and WebXR), and the analysis (Wilcoxon + Holm).

Imports stay light here: the server needs fastapi, the analysis scipy; import the submodules.
"""
