"""Draw the README's overview figure (book/images/overview.png) from the package.

Run: .venv/bin/python tools/make_readme_figure.py
"""

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from portdock import world, exact, plotting  # noqa: E402
from portdock.world.env import PortDockingEnv  # noqa: E402

OUT = Path(__file__).resolve().parents[1] / "book" / "images" / "overview.png"


def main() -> None:
    """Port image, expanded grid under high wind, and the optimal routes from both starts."""
    port = world.bundled()
    env = PortDockingEnv(port, wind="high", wind_seed=1)
    _, policy = exact.value_iteration(env, gamma=0.99)
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.3))
    axes[0].imshow(plt.imread(world.bundled_image_path()))
    axes[0].set_title("the bundled (synthetic) marina")
    axes[0].set_xticks([]), axes[0].set_yticks([])
    plotting.plot_map(port, env.model.layers, ax=axes[1],
                      title=f"grid, {env.expansion_depth} expansion layers, optimal routes under high wind")
    paths = [exact.nominal_path(env, policy, s) for s in port.starts]
    plotting.plot_paths(paths, ["from S1", "from S2"], ax=axes[1])
    fig.tight_layout()
    OUT.parent.mkdir(parents=True, exist_ok=True)
    tmp = OUT.with_suffix(".tmp.png")
    fig.savefig(tmp, dpi=90)
    tmp.replace(OUT)
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
