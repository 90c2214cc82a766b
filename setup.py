"""pointing-amp: learning to generate pointing gestures with AMP on MuJoCo (Deichler et al. 2023, reproduced)."""

from setuptools import find_packages, setup

setup(
    name="pointing-amp",
    version="0.1.0",
    description="Physically simulated humanoids that learn to point: AMP on rsl-rl + MuJoCo, evaluation and studies",
    long_description=open("README.md", encoding="utf-8").read(),
    long_description_content_type="text/markdown",
    python_requires=">=3.10",
    packages=find_packages(include=["pointing_task*", "rsl_amp*", "motions*", "moglow*", "experiments*"]),
    package_data={"pointing_task": ["study/static/*.*", "study/static/vendor/*.json", "study/static/vendor/*/*",
                                    "study/static/vendor/three/addons/webxr/*"],
                  "motions": ["synthetic/*.npz", "synthetic/*.json", "bvh_maps/*.yaml"],
                  "experiments": ["*.yaml", "policies/*/*/*"]},
    install_requires=[
        # torch: install torch==2.13.0 (the CPU wheel) *before* this package; see README.
        "torch>=2.6",
        "rsl-rl-lib>=5.5,<6",
        "mujoco>=4.0",  # mujoco.batch (the VecEnv steps all envs in one threaded C call)
        "numba>=0.60",  # the per-step loops of the env (pointing_task.kernels)
        "mink>=1.3",
        "qpsolvers[daqp]>=4.0",
        "gymnasium>=1.0",
        "numpy>=1.26",
        "scipy>=1.11",
        "scikit-learn>=1.4",
        "pandas>=2.0",
        "matplotlib>=3.8",
        "pyyaml>=6.0",
        "tqdm>=4.66",
        "imageio>=2.30",
        "imageio-ffmpeg>=0.5",  # ffmpeg inside the wheel: no apt ffmpeg needed for pointing render
        "onnx>=1.15",  # policy export (rsl-rl export_policy_to_onnx)
        "onnxscript>=0.2",
        "tensorboard>=2.14",
        "fastapi>=0.110",  # the perceptual-study server (pointing study serve)
        "uvicorn>=0.29",
        "httpx>=0.27",  # FastAPI's TestClient (pointing study simulate drives the app in-process)
    ],
    # playwright drives Debian's /usr/bin/chromium (apt install chromium); never `playwright install`
    # ray: `pointing train --ray` (experiments/fanout.py; docs/scaling.md); the tests run it on a local instance
    extras_require={"test": ["pytest>=8", "playwright>=1.40", "ray>=2.9"], "ray": ["ray>=2.9"]},
    entry_points={"console_scripts": ["pointing = experiments.cli:main"]},
)
