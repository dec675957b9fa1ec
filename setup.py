from pathlib import Path

from setuptools import find_packages, setup

setup(
    name="legged_ladder",
    version="0.1.0",
    description="Quadrupedal ladder climbing with RL on MuJoCo-Warp (reproduction of Vogel, Baines et al.)",
    long_description=Path(__file__).with_name("README.md").read_text(),
    long_description_content_type="text/markdown",
    python_requires=">=3.11",
    packages=find_packages(include=["legged_ladder", "legged_ladder.*", "rsl_rl_ext", "rsl_rl_ext.*"]),
    install_requires=[
        "torch",  # unpinned: GPU users keep their CUDA build; CI installs the CPU build first
        "mujoco==4.0.1",
        "mujoco-warp==4.0.0",
        "warp-lang==1.19.0",
        "rsl-rl-lib==5.5.1",
        "trimesh",
        "scipy",  # trimesh needs it for hulls, sampling and proximity
        "manifold3d",  # trimesh's boolean backend (hook geometry)
        "coacd",
        "gymnasium",
        "matplotlib",  # terrain preview, hook screening plots
        "tensorboard",
        "numpy",
    ],
    extras_require={
        "dev": ["pytest", "ruff==0.17.7", "imageio", "imageio-ffmpeg", "onnxruntime"],
        "video": ["imageio", "imageio-ffmpeg"],
    },
)
