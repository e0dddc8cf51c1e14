"""The paper's divergence experiment (section 8.1, Table 1, Fig. 4-5), reproduced.

Board 0.1 m x 0.1 m on a 0.5 mm grid with three Gaussian sources (Table 1, placed bottom-left,
middle, top-right as in Fig. 4); ground truth by the 5-point central difference on the full grid
(Eq. 6, as in the paper) and by the analytic Laplacian. The grid is randomly downsampled with rate
beta (Eq. 12); the Laplacian is estimated by radius search (r) and by k nearest neighbours with
``gfdm`` (degree 2 and 4, each with the default fixed Gaussian weight and with the adaptive weight
whose scale follows the local point spacing, ``LaplacianConfig(weight="adaptive")``), ``paper`` (Eq. 7-10) and robust_laplacian's point-cloud Laplacian
(-M^-1 L u, its own 30-neighbour tufted Delaunay; independent of r and k) as outside reference.
The same sample tilted by 30 degrees and wrapped on a cylinder checks that gfdm does not care.

The mean absolute error is taken over every sampled point within 6 mm of source 3 (where the error
concentrates) plus ``--eval-points`` random others (default 2000), weighted so that it is an
unbiased estimate of the mean over all points at which every method gives a value and the central
difference exists (not on the grid's border); this keeps r = 30 mm (11 000 neighbours per point
at beta = 0.99) affordable. The same stencils are applied to 0.05 K white noise (the camera's
NETD) to show how much each method amplifies it. Stencil rows are built only at those points (``at=``), their
neighbourhoods come from the whole sampled cloud.

Usage::

    .venv/bin/python bench/bench_laplacian_board.py --quick   # a few betas, radii and k (figures)
    .venv/bin/python bench/bench_laplacian_board.py           # the full grid of the paper
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from thermoteach_app.core import LaplacianConfig, build_laplacian_stencil

H = 0.0005  # grid step (m)
N_GRID = 201  # 0 .. 0.1 m inclusive
SOURCES = [(0.025, 0.025, 40.0, 0.01), (0.05, 0.05, 30.0, 0.005), (0.075, 0.075, 20.0, 0.001)]
AMBIENT_C = 22.0
CYLINDER_R = 0.05  # the board spans 2 rad (115 degrees) around it
TILT_DEG = 30.0

# k = 40 is beyond the paper's range: a footprint like robust_laplacian's 30 neighbours
QUICK = {"betas": [0.1, 0.3, 0.5, 0.7, 0.9, 0.99], "radii_mm": [5, 10, 15, 30], "ks": [40, 100, 300, 500]}
FULL = {
    "betas": [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 0.99],
    "radii_mm": [5, 8, 10, 15, 20, 25, 30],
    "ks": [40, 100, 200, 300, 400, 500],
}
ADAPTIVE = LaplacianConfig(weight="adaptive")
# (name, method, degree, config): gfdm with the default fixed Gaussian weight and with the
# adaptive weight whose scale follows the local point spacing (LaplacianConfig.weight)
METHODS = [("gfdm2", "gfdm", 2, None), ("gfdm4", "gfdm", 4, None), ("gfdm2a", "gfdm", 2, ADAPTIVE),
           ("gfdm4a", "gfdm", 4, ADAPTIVE), ("paper", "paper", 2, None)]  # fmt: skip
GFDM = ("gfdm2", "gfdm4", "gfdm2a", "gfdm4a")
LABEL = {"gfdm2": "gfdm deg 2", "gfdm4": "gfdm deg 4", "gfdm2a": "gfdm deg 2 adaptive",
         "gfdm4a": "gfdm deg 4 adaptive", "paper": "paper (Eq. 7-10)", "robust": "robust_laplacian"}  # fmt: skip


def board() -> dict[str, np.ndarray]:
    """Grid coordinates, temperature (degrees C), analytic and central-difference Laplacians."""
    g = np.arange(N_GRID) * H
    x, y = np.meshgrid(g, g, indexing="ij")
    u = np.full(x.shape, AMBIENT_C)
    lap = np.zeros(x.shape)
    for cx, cy, amp, s in SOURCES:
        r2 = (x - cx) ** 2 + (y - cy) ** 2
        e = amp * np.exp(-r2 / (2 * s * s))
        u += e
        lap += e * (r2 / s**4 - 2 / s**2)
    cd = np.full(x.shape, np.nan)
    cd[1:-1, 1:-1] = (u[2:, 1:-1] + u[:-2, 1:-1] + u[1:-1, 2:] + u[1:-1, :-2] - 4 * u[1:-1, 1:-1]) / H**2
    return {"xy": np.c_[x.ravel(), y.ravel()], "u": u.ravel(), "analytic": lap.ravel(), "cd": cd.ravel()}


def embed(xy: np.ndarray, geometry: str) -> np.ndarray:
    """Board points (N, 3) m: flat in z = 0, tilted 30 degrees in space, or wrapped on a cylinder."""
    if geometry == "flat":
        return np.c_[xy, np.zeros(len(xy))]
    if geometry == "tilted":
        rot = Rotation.from_euler("xz", [TILT_DEG, 17.0], degrees=True)  # off every axis
        return rot.apply(np.c_[xy, np.zeros(len(xy))]) + np.array([0.2, -0.1, 0.9])
    if geometry == "cylinder":  # x is arc length: the intrinsic (Laplace-Beltrami) truth is unchanged
        a = xy[:, 0]
        return np.c_[CYLINDER_R * np.sin(a / CYLINDER_R), xy[:, 1], CYLINDER_R * (1 - np.cos(a / CYLINDER_R))]
    raise ValueError(f"unknown geometry {geometry!r}")


def robust_lap(points: np.ndarray, u: np.ndarray) -> np.ndarray:
    """robust_laplacian's Laplacian of u, sign chosen so that u = x^2 + y^2 gives +4."""
    import robust_laplacian

    stiff, mass = robust_laplacian.point_cloud_laplacian(points)
    return -(stiff @ u) / mass.diagonal()


def check_robust_sign() -> None:
    g = np.arange(60) * 0.001
    x, y = np.meshgrid(g, g, indexing="ij")
    pts = np.c_[x.ravel(), y.ravel(), np.zeros(x.size)]
    lap = robust_lap(pts, pts[:, 0] ** 2 + pts[:, 1] ** 2)
    inner = (np.abs(pts[:, :2] - 0.03) < 0.02).all(axis=1)
    med = float(np.median(lap[inner]))
    if abs(med - 4.0) > 0.1:
        raise SystemExit(f"robust_laplacian sign/scale check failed: x^2+y^2 gave {med}, expected +4")


NOISE_K = 0.05  # FLIR A35 NETD (method notes): the paper's board is noise-free, the camera is not
SOURCE3_DISC_M = 0.006  # every point this close to source 3 is evaluated (its error dominates the mean)


def eval_points(xy: np.ndarray, has_cd: np.ndarray, n_eval: int, rng) -> tuple[np.ndarray, np.ndarray]:
    """Stratified sample of the points to evaluate, and their weights for an unbiased mean.

    The mean error is dominated by the few hundred points around source 3 (sigma 1 mm, peak
    -4e7 K/m^2) where no radius >= 5 mm resolves the source: those are all taken (weight 1), the
    rest randomly (weight = number of such points / number taken).
    """
    near3 = np.hypot(xy[:, 0] - SOURCES[2][0], xy[:, 1] - SOURCES[2][1]) < SOURCE3_DISC_M
    s3 = np.flatnonzero(near3 & has_cd)
    rest = np.flatnonzero(~near3 & has_cd)
    take = np.sort(rng.choice(rest, size=min(n_eval, rest.size), replace=False))
    at = np.r_[s3, take]
    return at, np.r_[np.ones(s3.size), np.full(take.size, rest.size / max(take.size, 1))]


def run(grid: dict, n_eval: int, seed: int, geometry_settings: list[tuple[str, float]]) -> dict:
    b = board()
    rng = np.random.default_rng(seed)
    results: list[dict] = []
    for beta in grid["betas"]:
        keep = np.flatnonzero(rng.random(len(b["u"])) < beta)
        xy, u = b["xy"][keep], b["u"][keep]
        noise = rng.normal(0.0, NOISE_K, keep.size)
        at, wts = eval_points(xy, np.isfinite(b["cd"][keep]), n_eval, rng)
        cd, an = b["cd"][keep][at], b["analytic"][keep][at]
        pts = {"flat": embed(xy, "flat")}
        robust: dict[str, tuple] = {}
        settings = [("r", r_mm / 1000.0) for r_mm in grid["radii_mm"]] + [("k", k) for k in grid["ks"]]
        for kind, val in settings:
            geoms = ["flat"] + [g for g, v in geometry_settings if kind == "r" and v == val]
            for geom in geoms:
                if geom not in pts:
                    pts[geom] = embed(xy, geom)
                if geom not in robust:
                    t0 = time.perf_counter()
                    rl = robust_lap(pts[geom], u)[at]
                    robust[geom] = (rl, robust_lap(pts[geom], noise)[at], time.perf_counter() - t0)
                est = {}
                for name, method, degree, cfg in METHODS:
                    t0 = time.perf_counter()
                    st = build_laplacian_stencil(
                        pts[geom], method=method, degree=degree, at=at, config=cfg,
                        radius=val if kind == "r" else None, k=val if kind == "k" else None,
                    )  # fmt: skip
                    dt = time.perf_counter() - t0
                    est[name] = (st @ u, st @ noise, dt)
                est["robust"] = robust[geom]
                common = np.all([np.isfinite(v) for v, _, _ in est.values()], axis=0)
                w = wts[common]
                row = {"beta": beta, "n_points": int(keep.size), kind: val, "geometry": geom,
                       "n_eval": int(common.sum()), "n_candidates": int(at.size)}  # fmt: skip
                for name, (v, vn, dt) in est.items():
                    row[f"{name}_err_cd"] = float(np.sum(np.abs(v - cd)[common] * w) / w.sum())
                    row[f"{name}_err_analytic"] = float(np.sum(np.abs(v - an)[common] * w) / w.sum())
                    row[f"{name}_noise"] = float(np.sum(np.abs(vn)[common] * w) / w.sum())
                    row[f"{name}_resolved"] = float(np.isfinite(v).mean())
                    row[f"{name}_s"] = dt
                results.append(row)
                print(
                    f"beta={beta:.2f} {kind}={val:<6} {geom:8s} n={common.sum():5d} "
                    + " ".join(f"{n}={row[f'{n}_err_cd']:.3g}" for n in est),
                    flush=True,
                )
    return {"grid": grid, "n_eval": n_eval, "seed": seed, "noise_k": NOISE_K, "rows": results}


def plot(res: dict, out: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = res["rows"]
    betas = res["grid"]["betas"]
    paths = []

    def series(kind, val, name, ref="cd", geom="flat"):
        return [next(r[f"{name}_err_{ref}"] for r in rows if r.get(kind) == val and r["beta"] == b
                     and r["geometry"] == geom) for b in betas]  # fmt: skip

    for kind, vals, label in [("r", [v / 1000 for v in res["grid"]["radii_mm"]], "r = {:.0f} mm"),
                              ("k", res["grid"]["ks"], "k = {}")]:  # fmt: skip
        names = ["gfdm2", "gfdm4", "gfdm2a", "gfdm4a", "paper"]
        fig, axes = plt.subplots(1, len(names), figsize=(5 * len(names), 4.5), sharey=True)
        for ax, name in zip(axes, names, strict=True):
            title = LABEL[name]
            for v in vals:
                ax.plot(
                    betas, series(kind, v, name), "o-", label=label.format(v * 1000 if kind == "r" else v)
                )
            ax.plot(betas, series(kind, vals[0], "robust"), "k--", label="robust_laplacian")
            ax.set_title(f"{title}, {'radius' if kind == 'r' else 'k-NN'} search")
            ax.set_xlabel("downsampling rate beta")
            ax.set_yscale("log")
            ax.grid(True, which="both", alpha=0.3)
        axes[0].set_ylabel("mean |error| vs central difference (K/m^2)")
        axes[0].legend(fontsize=8)
        fig.tight_layout()
        p = out / f"laplacian_board_{'rnn' if kind == 'r' else 'knn'}.png"
        fig.savefig(p, dpi=110)
        plt.close(fig)
        paths.append(p)

    fig, axes = plt.subplots(1, 3, figsize=(18, 5))
    for ax, ref in zip(axes, ["cd", "analytic", "noise"], strict=True):
        key = "noise" if ref == "noise" else f"err_{ref}"

        def ser(kind, val, name, key=key):
            return [next(r[f"{name}_{key}"] for r in rows if r.get(kind) == val and r["beta"] == b
                         and r["geometry"] == "flat") for b in betas]  # fmt: skip

        ax.plot(betas, ser("r", 0.005, "gfdm2"), "o-", label="gfdm deg 2, r = 5 mm")
        ax.plot(betas, ser("r", 0.01, "gfdm4"), "s-", label="gfdm deg 4, r = 10 mm")
        ax.plot(betas, ser("r", 0.005, "gfdm2a"), "o:", label="gfdm deg 2 adaptive, r = 5 mm")
        ax.plot(betas, ser("r", 0.01, "gfdm4a"), "s:", label="gfdm deg 4 adaptive, r = 10 mm")
        ax.plot(betas, ser("r", 0.005, "gfdm4"), "^-", label="gfdm deg 4, r = 5 mm")
        ax.plot(betas, ser("k", 40, "gfdm4"), "x-", label="gfdm deg 4, k = 40")
        ax.plot(betas, ser("r", 0.015, "paper"), "d-", label="paper, r = 15 mm")
        ax.plot(betas, ser("k", 500, "paper"), "v-", label="paper, k = 500")
        ax.plot(betas, ser("r", 0.005, "robust"), "k--", label="robust_laplacian")
        ax.set_title({"cd": "mean |error| vs central difference", "analytic": "mean |error| vs analytic",
                      "noise": f"mean |Laplacian| of {NOISE_K} K white noise"}[ref])  # fmt: skip
        ax.set_xlabel("downsampling rate beta")
        ax.set_ylabel("K/m^2")
        ax.set_yscale("log")
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    p = out / "laplacian_board_best.png"
    fig.savefig(p, dpi=110)
    plt.close(fig)
    paths.append(p)

    geo = [r for r in rows if r["geometry"] != "flat"]
    if geo:
        fig, ax = plt.subplots(figsize=(10, 7))
        pairs = [(0.005, "gfdm2"), (0.01, "gfdm4"), (0.005, "gfdm2a"), (0.01, "gfdm4a"), (0.005, "paper")]
        for (r_m, name), mk in zip(pairs, "os^vd", strict=True):
            for geom, ls in [("flat", "-"), ("tilted", "--"), ("cylinder", ":")]:
                ys = [next((r[f"{name}_err_cd"] for r in rows if r.get("r") == r_m and r["beta"] == b
                            and r["geometry"] == geom), np.nan) for b in betas]  # fmt: skip
                ax.plot(betas, ys, mk + ls, label=f"{name} r = {r_m * 1000:.0f} mm, {geom}")
        ax.set_xlabel("downsampling rate beta")
        ax.set_ylabel("mean |error| vs central difference (K/m^2)")
        ax.set_yscale("log")
        ax.set_title("the same board flat, tilted 30 degrees, wrapped on a cylinder (R = 50 mm)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7, ncol=3, loc="upper center", bbox_to_anchor=(0.5, -0.12))
        fig.tight_layout()
        p = out / "laplacian_board_geometry.png"
        fig.savefig(p, dpi=110)
        plt.close(fig)
        paths.append(p)
    return paths


def plot_fields(out: Path, beta: float = 0.5, seed: int = 0) -> Path:
    """Fig. 4/6-like maps: truth, gfdm estimate and its error on one downsampled board."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    b = board()
    keep = np.flatnonzero(np.random.default_rng(seed).random(len(b["u"])) < beta)
    xy, u, cd = b["xy"][keep], b["u"][keep], b["cd"][keep]
    pts = embed(xy, "flat")
    est2 = build_laplacian_stencil(pts, radius=0.005, degree=2) @ u
    est4 = build_laplacian_stencil(pts, radius=0.01, degree=4) @ u
    pap = build_laplacian_stencil(pts, radius=0.015, method="paper") @ u
    rl = robust_lap(pts, u)
    fig, axes = plt.subplots(2, 5, figsize=(20, 7.5))
    lim = 2.5e6
    panels = [(u, "temperature (C)", "inferno", None), (cd, "central difference (truth)", "RdBu_r", lim),
              (est2, "gfdm deg 2, r = 5 mm", "RdBu_r", lim), (est4, "gfdm deg 4, r = 10 mm", "RdBu_r", lim),
              (pap, "paper, r = 15 mm", "RdBu_r", lim)]  # fmt: skip
    for ax, (v, title, cmap, vl) in zip(axes[0], panels, strict=True):
        sc = ax.scatter(xy[:, 0] * 1000, xy[:, 1] * 1000, c=v, s=1, cmap=cmap,
                        vmin=-vl if vl else None, vmax=vl)  # fmt: skip
        ax.set_title(title)
        fig.colorbar(sc, ax=ax, shrink=0.8)
    errs = [(rl, "robust_laplacian"), (est2, "gfdm deg 2, r = 5 mm"), (est4, "gfdm deg 4, r = 10 mm"),
            (pap, "paper, r = 15 mm")]  # fmt: skip
    axes[1, 0].scatter(xy[:, 0] * 1000, xy[:, 1] * 1000, c=rl, s=1, cmap="RdBu_r", vmin=-lim, vmax=lim)
    axes[1, 0].set_title("robust_laplacian")
    for ax, (v, title) in zip(axes[1, 1:], errs, strict=True):
        sc = ax.scatter(xy[:, 0] * 1000, xy[:, 1] * 1000, c=np.abs(v - cd), s=1, cmap="magma",
                        vmin=0, vmax=5e5)  # fmt: skip
        ax.set_title(f"|error| {title}")
        fig.colorbar(sc, ax=ax, shrink=0.8)
    for ax in axes.ravel():
        ax.set_aspect("equal")
        ax.set_xlabel("x (mm)")
    fig.suptitle(
        f"paper's board, beta = {beta}: Laplacian in K/m^2 (colour clipped at 2.5e6; source 3 peaks at -4e7)"
    )
    fig.tight_layout()
    p = out / "laplacian_board_fields.png"
    fig.savefig(p, dpi=90)
    plt.close(fig)
    return p


def check_targets(res: dict) -> list[str]:
    """The issue's targets: gfdm below robust at every beta; tilted/cylinder within 5 % of flat."""
    lines = []
    rows = res["rows"]
    for r_m, name in [(0.005, "gfdm2"), (0.01, "gfdm4"), (0.005, "gfdm2a"), (0.01, "gfdm4a")]:
        for ref in ("cd", "analytic"):
            sel = [r for r in rows if r.get("r") == r_m and r["geometry"] == "flat"]
            missed = [r["beta"] for r in sel if not r[f"{name}_err_{ref}"] < r[f"robust_err_{ref}"]]
            ratios = " ".join(
                f"{r['beta']}:{r[f'{name}_err_{ref}'] / r[f'robust_err_{ref}']:.2f}" for r in sel
            )
            lines.append(f"{name} r={r_m * 1000:.0f}mm below robust (vs {ref}): "
                         f"{'every beta' if not missed else f'missed at beta {missed}'}; ratio {ratios}")  # fmt: skip
    for r in rows:
        if r["geometry"] == "flat":
            continue
        flat = next(
            f for f in rows if f["geometry"] == "flat" and f["beta"] == r["beta"] and f.get("r") == r.get("r")
        )
        parts = []
        for name in (*GFDM, "paper", "robust"):
            dev = r[f"{name}_err_cd"] / flat[f"{name}_err_cd"] - 1
            parts.append(
                f"{name} {dev:+.2%}" + ("" if name in ("paper", "robust") or abs(dev) <= 0.05 else " MISSED")
            )
        lines.append(f"{r['geometry']} beta={r['beta']} r={r['r'] * 1000:.0f}mm vs flat: " + ", ".join(parts))
    return lines


def markdown_tables(res: dict) -> str:
    """The figures of docs/results.md, as markdown tables (K/m^2)."""
    rows = res["rows"]
    betas = res["grid"]["betas"]

    def get(beta, kind, val, name, key, geom="flat"):
        return next(r[f"{name}_{key}"] for r in rows if r["beta"] == beta and r.get(kind) == val
                    and r["geometry"] == geom)  # fmt: skip

    cols = [("r", 0.005, "gfdm2", "gfdm deg 2, r 5 mm"), ("r", 0.01, "gfdm4", "gfdm deg 4, r 10 mm"),
            ("r", 0.005, "gfdm2a", "adaptive deg 2, r 5 mm"), ("r", 0.01, "gfdm4a", "adaptive deg 4, r 10 mm"),
            ("r", 0.005, "gfdm4", "gfdm deg 4, r 5 mm"), ("k", 40, "gfdm4", "gfdm deg 4, k 40"),
            ("r", 0.015, "paper", "paper, r 15 mm"), ("k", 500, "paper", "paper, k 500"),
            ("r", 0.005, "robust", "robust_laplacian")]  # fmt: skip
    out = []
    for key, title in [("err_cd", "mean |error| vs central difference"), ("err_analytic", "mean |error| vs analytic"),
                       ("noise", f"mean |Laplacian| of {res.get('noise_k', NOISE_K)} K white noise")]:  # fmt: skip
        out.append(f"\n{title} (K/m^2):\n")
        out.append("| beta | " + " | ".join(c[3] for c in cols) + " |")
        out.append("|---" * (len(cols) + 1) + "|")
        for b in betas:
            out.append(f"| {b} | " + " | ".join(f"{get(b, k, v, n, key):.3g}" for k, v, n, _ in cols) + " |")
    out.append(
        "\nradius sweep, gfdm deg 2 / gfdm deg 4 / paper, mean |error| vs central difference (K/m^2):\n"
    )
    radii = [r / 1000 for r in res["grid"]["radii_mm"]]
    out.append("| beta | " + " | ".join(f"r {r * 1000:.0f} mm" for r in radii) + " |")
    out.append("|---" * (len(radii) + 1) + "|")
    for b in betas:
        cells = [
            "/".join(f"{get(b, 'r', r, n, 'err_cd'):.2g}" for n in ("gfdm2", "gfdm4", "paper")) for r in radii
        ]
        out.append(f"| {b} | " + " | ".join(cells) + " |")
    out.append("\nk sweep, gfdm deg 2 / gfdm deg 4 / paper (K/m^2):\n")
    ks = res["grid"]["ks"]
    out.append("| beta | " + " | ".join(f"k {k}" for k in ks) + " |")
    out.append("|---" * (len(ks) + 1) + "|")
    for b in betas:
        cells = [
            "/".join(f"{get(b, 'k', k, n, 'err_cd'):.2g}" for n in ("gfdm2", "gfdm4", "paper")) for k in ks
        ]
        out.append(f"| {b} | " + " | ".join(cells) + " |")
    out.append(
        "\nsame board tilted / on a cylinder, error relative to flat (gfdm2, gfdm4, gfdm2a, gfdm4a, paper, robust):\n"
    )
    out.append("| beta | r | tilted | cylinder |")
    out.append("|---|---|---|---|")
    for b in betas:
        for r in sorted({x["r"] for x in rows if x["geometry"] != "flat"}):
            cells = []
            for geom in ("tilted", "cylinder"):
                cells.append(", ".join(f"{get(b, 'r', r, n, 'err_cd', geom) / get(b, 'r', r, n, 'err_cd') - 1:+.1%}"
                                       for n in (*GFDM, "paper", "robust")))  # fmt: skip
            out.append(f"| {b} | {r * 1000:.0f} mm | " + " | ".join(cells) + " |")
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--quick", action="store_true", help="betas 0.1..0.99 (6), r 5/10/15/30 mm, k 40/100/300/500"
    )
    ap.add_argument("--eval-points", type=int, default=2000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=Path("docs/img"))
    ap.add_argument("--json", type=Path, default=None, help="write all figures as JSON here")
    args = ap.parse_args(argv)
    check_robust_sign()
    grid = QUICK if args.quick else FULL
    t0 = time.perf_counter()
    res = run(grid, args.eval_points, args.seed, [("tilted", 0.005), ("cylinder", 0.005),
                                                  ("tilted", 0.01), ("cylinder", 0.01)])  # fmt: skip
    res["wall_s"] = time.perf_counter() - t0
    args.out.mkdir(parents=True, exist_ok=True)
    paths = plot(res, args.out) + [plot_fields(args.out)]
    lines = check_targets(res)
    res["targets"] = lines
    print("\n".join(lines))
    print(markdown_tables(res))
    print("figures:", *map(str, paths))
    print(f"wall time {res['wall_s']:.0f} s")
    if args.json:
        args.json.write_text(json.dumps(res, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
