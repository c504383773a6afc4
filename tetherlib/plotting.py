"""Figures in the paper's style (six gray shades, black → white, white = full) and a perceptual variant.

The paper splits 0–100 % into six shades but gives the edges only in words;
the book's choice, stated once here:

* deployment of one IP and AD: [0, 10), [10, 25), [25, 50), [50, 75), [75, 100), 100 %;
* PFD: 0 %, (0, 25), [25, 50), [50, 75), [75, 100), 100 % (a shade for exactly 0, as the paper says).

Both keep the paper's readable boundaries (25, 50, 75 %) and its two
special shades; "the bottom two shades together are [0, 25) %" (Section VI.A)
holds for the AD bins.
"""

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.colors import BoundaryNorm, ListedColormap

DEPLOYMENT_LABELS = ("[0, 10)", "[10, 25)", "[25, 50)", "[50, 75)", "[75, 100)", "100")
PFD_LABELS = ("0", "(0, 25)", "[25, 50)", "[50, 75)", "[75, 100)", "100")
PAPER_GRAYS = ListedColormap([str(level) for level in np.linspace(0.0, 1.0, 6)], name="paper_grays")
PERCEPTUAL = "viridis"


def deployment_shade(percent, full):
    """Shade index 0–5 of deployments in %, with ``full`` marking exactly-full entries (AD/IP bins)."""
    percent = np.asarray(percent, dtype=float)
    shade = np.digitize(percent, [10.0, 25.0, 50.0, 75.0])
    return np.where(full, 5, np.minimum(shade, 4))


def pfd_shade(percent):
    """Shade index 0–5 of PFD values in % (PFD bins)."""
    percent = np.asarray(percent, dtype=float)
    shade = np.where(percent <= 0.0, 0, 1 + np.digitize(percent, [25.0, 50.0, 75.0]))
    return np.where(percent >= 100.0, 5, np.minimum(shade, 4))


def _shade_image(ax, shade, extent, labels, xlabel, ylabel):
    image = ax.imshow(shade, origin="lower", extent=extent, aspect="auto", cmap=PAPER_GRAYS,
                      norm=BoundaryNorm(np.arange(-0.5, 6.5), 6), interpolation="nearest")
    bar = ax.figure.colorbar(image, ax=ax, ticks=range(6))
    bar.ax.set_yticklabels(labels)
    bar.set_label("%")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    return image


def _attitude_extent(result):
    half = 0.5 * (result.roll_deg[1] - result.roll_deg[0])
    return (result.roll_deg[0] - half, result.roll_deg[-1] + half,
            result.pitch_deg[0] - half, result.pitch_deg[-1] + half)


def plot_attitude_map(ax, result, style="paper"):
    """Final length over the IP plane (θ₀ vertical, φ₀ horizontal), as Figs. 3b–11b.

    ``style="paper"``: six gray shades; ``"perceptual"``: continuous colour map of L̃ in %.
    """
    from .core.stepper import FULL

    xlabel, ylabel = r"initial roll $\phi_0$ (deg)", r"initial pitch $\theta_0$ (deg)"
    percent = 100.0 * result.final_length
    if style == "paper":
        _shade_image(ax, deployment_shade(percent, result.outcome == FULL), _attitude_extent(result),
                     DEPLOYMENT_LABELS, xlabel, ylabel)
    else:
        image = ax.imshow(percent, origin="lower", extent=_attitude_extent(result), aspect="auto",
                          cmap=PERCEPTUAL, vmin=0, vmax=100, interpolation="nearest")
        ax.figure.colorbar(image, ax=ax, label=r"final length $\tilde L$ (% of $L_f$)")
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
    ax.set_xticks(np.arange(-90, 91, 30))
    ax.set_yticks(np.arange(-90, 91, 30))
    ax.set_title(f"AD = {result.average_deployment:.2f} %, PFD = {result.full_deployment:.2f} %", fontsize=10)


def plot_attitude_surface(ax, result):
    """3-D surface of the final length over the IP plane, as Figs. 3a–11a (``ax`` is a 3-D axes)."""
    roll, pitch = np.meshgrid(result.roll_deg, result.pitch_deg)
    ax.plot_surface(roll, pitch, 100.0 * result.final_length, cmap="gray", vmin=-20, vmax=100,
                    edgecolor="0.3", linewidth=0.2)
    ax.set_xlabel(r"$\phi_0$ (deg)")
    ax.set_ylabel(r"$\theta_0$ (deg)")
    ax.set_zlabel(r"$\tilde L$ (% of $L_f$)")
    ax.set_zlim(0, 100)


def _quantity(grid, quantity):
    if quantity == "AD":
        values = grid.average_deployment
        return values, deployment_shade(values, grid.full_deployment >= 100.0), DEPLOYMENT_LABELS
    if quantity == "PFD":
        values = grid.full_deployment
        return values, pfd_shade(values), PFD_LABELS
    raise ValueError(f"quantity must be 'AD' or 'PFD', got {quantity!r}")


def plot_parameter_grid(ax, grid, quantity="AD", style="paper", annotate=False):
    """AD or PFD on the grid of (L̃′₀ columns, T̃₀ rows), one cell per pair, as Figs. 12, 13, 16, 17, 22."""
    values, shade, labels = _quantity(grid, quantity)
    extent = (-0.5, grid.lp0.size - 0.5, -0.5, grid.tension.size - 0.5)
    xlabel, ylabel = r"$\tilde L'_0$", r"$\tilde T_0$"
    if style == "paper":
        _shade_image(ax, shade, extent, labels, xlabel, ylabel)
    else:
        image = ax.imshow(values, origin="lower", extent=extent, aspect="auto", cmap=PERCEPTUAL,
                          vmin=0, vmax=100, interpolation="nearest")
        ax.figure.colorbar(image, ax=ax, label=f"{quantity} (%)")
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
    every = max(1, grid.lp0.size // 15)
    ax.set_xticks(range(0, grid.lp0.size, every))
    ax.set_xticklabels([f"{v:g}" for v in grid.lp0[::every]], rotation=90, fontsize=7)
    every = max(1, grid.tension.size // 15)
    ax.set_yticks(range(0, grid.tension.size, every))
    ax.set_yticklabels([f"{v:g}" for v in grid.tension[::every]], fontsize=7)
    ax.set_xticks(np.arange(-0.5, grid.lp0.size), minor=True)
    ax.set_yticks(np.arange(-0.5, grid.tension.size), minor=True)
    ax.grid(which="minor", color="0.5", linewidth=0.3)
    ax.tick_params(which="minor", length=0)
    if annotate:
        for i in range(grid.tension.size):
            for j in range(grid.lp0.size):
                ax.text(j, i, f"{values[i, j]:.0f}", ha="center", va="center", fontsize=7,
                        color="black" if shade[i, j] >= 3 else "white")


def plot_log_map(ax, grid, quantity="AD", style="paper", marks=()):
    """AD or PFD over log-spaced (L̃′₀, T̃₀), as Figs. 14, 15, 18, 19; ``marks`` are (L̃′₀, T̃₀, label)."""
    values, shade, labels = _quantity(grid, quantity)

    def edges(v):
        logs = np.log(v)
        middle = 0.5 * (logs[1:] + logs[:-1])
        return np.exp(np.concatenate([[2 * logs[0] - middle[0]], middle, [2 * logs[-1] - middle[-1]]]))

    x, y = edges(grid.lp0), edges(grid.tension)
    if style == "paper":
        mesh = ax.pcolormesh(x, y, shade, cmap=PAPER_GRAYS, norm=BoundaryNorm(np.arange(-0.5, 6.5), 6))
        bar = ax.figure.colorbar(mesh, ax=ax, ticks=range(6))
        bar.ax.set_yticklabels(labels)
        bar.set_label(f"{quantity} (%)")
    else:
        mesh = ax.pcolormesh(x, y, values, cmap=PERCEPTUAL, vmin=0, vmax=100)
        ax.figure.colorbar(mesh, ax=ax, label=f"{quantity} (%)")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(r"$\tilde L'_0$")
    ax.set_ylabel(r"$\tilde T_0$")
    for lp0, tension, label in marks:
        ax.plot(lp0, tension, marker="o", markersize=7, markerfacecolor="none", markeredgecolor="red",
                markeredgewidth=1.8)
        ax.annotate(label, (lp0, tension), textcoords="offset points", xytext=(6, 6), color="red", fontsize=8)


def attitude_figure(result, title=""):
    """One paper figure: 3-D surface (a) and shaded map (b) side by side."""
    figure = plt.figure(figsize=(11, 4.2))
    surface = figure.add_subplot(1, 2, 1, projection="3d")
    plot_attitude_surface(surface, result)
    plot_attitude_map(figure.add_subplot(1, 2, 2), result)
    if title:
        figure.suptitle(title, fontsize=11)
    figure.tight_layout()
    return figure
