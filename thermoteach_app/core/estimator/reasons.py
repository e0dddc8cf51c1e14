"""Why a contact path is short, and whether it came from the heat trace alone: one line each.

Pure functions over a :class:`~thermoteach_app.core.contact_path.ContactPath`'s parameters (the
estimator's counts, ``estimator_stats``), for ``process`` and the app, which imports them
without the estimator.
"""

from __future__ import annotations

from thermoteach_app.core.contact_path import ContactPath


def shortfall_reason(path: ContactPath) -> str | None:
    """Why a contact path holds no or far fewer points than the recording's touching frames, or None.

    Reads the estimator's counts (``parameters["estimator_stats"]``, written by
    :func:`estimate_contact_path`). A path with points for at least half of the frames with a
    touch is no shortfall. The reason is one line with the counts that show where the frames
    were lost: frames with a hand, frames with a touch, regions paired, regions decided.
    """
    st = path.parameters.get("estimator_stats")
    if not isinstance(st, dict):
        return None
    touch = int(st.get("frames_with_touch", 0))
    if len(path) > 0 and len(path) >= 0.5 * touch:
        return None
    counts = (
        f"{st.get('frames', 0)} frames, {st.get('frames_with_hand', 0)} with a hand, "
        f"{st.get('frames_with_fingertip', 0)} with a fingertip, {touch} with a touch, "
        f"{st.get('regions_paired', 0)} regions paired, {st.get('regions_decided', 0)} decided, "
        f"{st.get('regions_expired', 0)} given up with the spot hidden"
    )
    if st.get("frames_with_hand", 0) == 0:
        why = "no hand was seen (segmentation found no hand points)"
    elif touch == 0:
        est = path.parameters.get("estimator")
        gap = None
        if isinstance(est, dict):
            gap = est.get("touch_start_gap_m", est.get("touch_gap_m"))
        limit = (
            f" (a touch begins at a gap under {1e3 * float(gap):.2g} mm)"
            if isinstance(gap, (int, float))
            else ""
        )
        low = st.get("lowest_gap_m")
        if low is not None:
            why = (
                "the hand never touched the object: the fitted fingertip stayed at least "
                f"{1e3 * float(low):.1f} mm above the surface{limit}"
            )
        else:
            why = (
                f"no fingertip could be fitted near the object in any of the {st.get('frames_with_hand', 0)} "
                "frames with a hand (a hover well above it, or a finger that touched where the 3D sensor "
                "did not see its tip: hidden behind the hand or in the depth's shadow)"
            )
            fb = path.parameters.get("trace_fallback")
            if isinstance(fb, dict):
                why += (
                    f"; nor did the heat show a trace ({fb.get('fresh_heat_pixels', 0)} pixels of fresh heat)"
                )
    elif st.get("regions_paired", 0) == 0:
        why = "the finger never moved far enough from where it touched for the heat trace to be seen"
    else:
        why = f"only {len(path)} contact points for {touch} frames with a touch"
    return f"{why}: {counts}"


def trace_fallback_note(path: ContactPath) -> str | None:
    """One line saying that the path is the heat trace's alone (no fingertip seen), or None."""
    fb = path.parameters.get("trace_fallback")
    if not isinstance(fb, dict) or not fb.get("used") or len(path) == 0:
        return None
    st = path.parameters.get("estimator_stats")
    touch = int(st.get("frames_with_touch", 0)) if isinstance(st, dict) else 0
    why = (
        "no touch was seen (the 3D sensor never saw the fingertip near the surface)"
        if touch == 0
        else f"the fingertip gave fewer than 2 contact points ({touch} frames with a touch)"
    )
    return (
        f"{why}: the {len(path)} contact points follow the heat trace alone "
        f"({fb.get('fresh_heat_pixels', 0)} pixels of fresh heat), placed where the heat first showed; "
        "check the path before running it"
    )
