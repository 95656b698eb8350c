"""``navga3c show``: pictures of a map and of what the robot senses at its start pose (Fig. 3, Fig. 4b)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from PIL import Image  # noqa: E402

from navga3c.envs.mujoco_env import MujocoNavEnv  # noqa: E402
from navga3c.envs.signals import DEPTH_BIN_EDGES, DEPTH_CLASSES  # noqa: E402


def plot_depth_label(ax: plt.Axes, label: np.ndarray, title: str) -> None:
    """A 4 × 16 depth label as an image, near dark, far bright, classes written in the cells."""
    ax.imshow(label, cmap="viridis", vmin=0, vmax=DEPTH_CLASSES - 1)
    for (r, c), value in np.ndenumerate(label):
        ax.text(c, r, str(value), ha="center", va="center", fontsize=7, color="w" if value < 4 else "k")
    ax.set_title(title)
    ax.set_xticks([])
    ax.set_yticks([])


def show(map_name: str, out_dir: Path, image_size: int = 84) -> list[Path]:
    """Write topdown.png, camera.png, depth.png, depth_label.png and overview.png; return their paths."""
    out_dir.mkdir(parents=True, exist_ok=True)
    env = MujocoNavEnv(map_name, image_size=image_size, render_mode="rgb_array")
    obs, info = env.reset(seed=0)
    depth, label, top = env.last_depth, info["depth_label"], env.render()
    env.close()
    assert depth is not None and top is not None, "reset gives a depth image and rgb_array renders"
    scale = max(1, 336 // image_size)
    paths = [out_dir / name for name in ("topdown.png", "camera.png", "depth.png", "depth_label.png", "overview.png")]
    Image.fromarray(top).save(paths[0])
    Image.fromarray(obs["rgb"]).resize((image_size * scale,) * 2, Image.Resampling.NEAREST).save(paths[1])

    fig, ax = plt.subplots(figsize=(4, 3.4))
    im = ax.imshow(depth, cmap="viridis")
    fig.colorbar(im, ax=ax, label="depth (m)")
    ax.set_title("camera depth")
    fig.savefig(paths[2], dpi=110, bbox_inches="tight")
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(6, 2))
    plot_depth_label(ax, label, f"depth label (4×16, classes 0..7, edges {list(DEPTH_BIN_EDGES)} m)")
    fig.savefig(paths[3], dpi=110, bbox_inches="tight")
    plt.close(fig)

    fig, axes = plt.subplots(1, 4, figsize=(16, 4))
    axes[0].imshow(top)
    axes[0].set_title(f"map {map_name} (start pose)")
    axes[1].imshow(obs["rgb"])
    axes[1].set_title("camera")
    axes[2].imshow(depth, cmap="viridis")
    axes[2].set_title("depth")
    plot_depth_label(axes[3], label, "depth label")
    for ax in axes[:3]:
        ax.set_xticks([])
        ax.set_yticks([])
    fig.savefig(paths[4], dpi=100, bbox_inches="tight")
    plt.close(fig)
    return paths


def show_randomized(map_name: str, out: Path, views: int = 8, image_size: int = 84) -> Path:
    """One picture of ``views`` camera images at the start pose, each episode under its own domain
    randomization (seeds 0, 1, ...)."""
    env = MujocoNavEnv(map_name, image_size=image_size, sim={"randomize": {"enabled": True}})
    images = []
    for seed in range(views):
        obs, _ = env.reset(seed=seed)
        images.append(obs["rgb"])
    env.close()
    columns = min(views, 4)
    rows = [np.concatenate(images[i : i + columns], axis=1) for i in range(0, views - views % columns, columns)]
    picture = Image.fromarray(np.concatenate(rows, axis=0))
    out.parent.mkdir(parents=True, exist_ok=True)
    picture.resize((picture.width * 2, picture.height * 2), Image.Resampling.NEAREST).save(out)
    return out


def show_families(out: Path, seeds: int = 3, first_seed: int = 1000) -> Path:
    """One PNG with ``seeds`` maps of each procedural family (validation seeds by default: pictures are
    not a use of the test maps), top-down, north up, at one scale."""
    from navga3c.envs.topdown import map_image
    from navga3c.sim.procedural import FAMILIES, GeneratorConfig, generate

    fig, axes = plt.subplots(len(FAMILIES), seeds, figsize=(3.2 * seeds, 3.0 * len(FAMILIES)))
    for row, family in enumerate(FAMILIES):
        for col in range(seeds):
            world = generate(first_seed + col, GeneratorConfig(family=family))
            ax = axes[row, col]
            ax.imshow(map_image(world, 4), extent=(0, world.width, 0, world.height))
            ax.set_xlim(0, 20)
            ax.set_ylim(0, 20)
            ax.set_title(f"{world.name} ({world.width:.0f} × {world.height:.0f} m)", fontsize=8)
            ax.tick_params(labelsize=6)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=80)
    plt.close(fig)
    return out
