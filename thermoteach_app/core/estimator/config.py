"""Configuration of the contact estimator (paper modules 2-3): one typed, frozen object.

Every parameter the paper does not give is a default of ours; each attribute says its reason
(see also ``docs/estimator.md`` and ``../shared/notes/method.md``). Lengths in metres, times in
seconds, temperatures in degrees Celsius.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

#: The four estimators: the paper's methods 1-3 and ours.
METHODS: tuple[str, ...] = ("anchor", "temperature", "divergence", "spatiotemporal")
#: How touch and anchor are found: the fingertip's fitted shape (ours) or the paper's ring.
ANCHOR_METHODS: tuple[str, ...] = ("fingertip", "ring")


@dataclass(frozen=True)
class EstimatorConfig:
    """Parameters of the contact estimator.

    Attributes
    ----------
    method:
        ``"anchor"`` (paper method 1: the anchor point is the contact point), ``"temperature"``
        (method 2: likelihood rising with temperature), ``"divergence"`` (method 3, the paper's:
        likelihood falling with the surface Laplacian of temperature) or ``"spatiotemporal"``
        (ours: the divergence combined with the observed cooling rate dT/dt of each candidate
        point in the frames after the finger uncovered it). Default ``"divergence"``.
    anchor_method:
        ``"fingertip"`` (default, ours: :mod:`~thermoteach_app.core.estimator.fingertip`): the
        object surface is fitted around the hand and extended under it, a capsule is fitted to
        the visible fingertip, a touch is a gap between capsule and surface below
        ``touch_gap_m`` and the anchor is the foot of the tip sphere's centre: the same from
        any viewpoint. ``"ring"``: the paper's section 5.1 (the ring's centroid; a touch is an
        object point within ``touch_threshold_m`` of the hand), which sees nothing when the 3D
        sensor looks along the surface normal (the visible hand and object points are then a
        finger radius apart).
    touch_gap_m:
        ``fingertip``: a touch goes on while the fitted tip sphere is less than this above the
        fitted surface (it begins below ``touch_start_gap_m``). Default 1.5 mm: a finger
        hovering 5 mm above is refused with a wide margin; the gap of a resting fingertip
        scatters by 0.3 mm about its indentation (0 for a rigid tip, -0.7 to -1.7 mm on the
        simulated strokes: the tip presses into the surface by a^2 / 2r).
    touch_start_gap_m:
        ``fingertip``: a touch *begins* only below this gap, and then goes on while the gap
        stays below ``touch_gap_m`` (hysteresis). Default 0.75 mm. The frame before a
        touch-down shows the descending finger 1.2-2.5 mm above the surface on the simulated
        line experiment and 0.4-0.9 mm on held-out-like recordings at 20 fps; at 1.5 mm those
        read as touches, a frame early, with the contact point where the finger hovered. The
        first frame of a touch reads at most 0.23 mm on those recordings and below -0.17 mm on
        the stroke corpus, and a touching finger rarely reads more than 0.3 mm (held-out-like
        recordings: maximum 0.30 mm over 662 frames); above 0.75 mm mid-stroke the hysteresis
        keeps the touch. A touch also ends when the hand leaves, or after ``pair_max_gap_s``
        without one.
    finger_radius_bounds_m:
        ``fingertip``: allowed range of the fitted finger radius (adult index fingers have 6 to
        11 mm; (4, 14) mm leaves room for a glove).
    ring_inner_m, ring_outer_m:
        ``ring``: d1 and d2 of section 5.1: the anchor is the centroid of the object points whose distance
        to their nearest hand point lies in ``[d1, d2)``. d1 = 3 mm lies above the 3D sensor's
        noise plus the error of the segmentation at the hand's boundary (points closer than that
        may be mislabelled finger); d2 = 10 mm is about a finger's half-width, so the ring hugs
        the fingertip.
    touch_threshold_m:
        ``ring``: the hand touches the object only if its nearest point is within this distance of an
        object point; farther is hovering: no contact in that frame. Default 5 mm (method.md):
        above the depth noise and the boundary error, below the height of a lifted finger.
    min_ring_points:
        Fewer ring points than this is no ring (no contact). Default 10: a centroid of fewer
        points is dominated by noise and by the occlusion shadow.
    ring_link_m:
        The ring is the largest set of ring points linked by steps of at most this. Default
        4 mm: about 2 point spacings of a half-resolution cloud (7 at full), far below the gap
        between the fingertip's ring and that of another part of the hand or of a stray
        mislabelled point.
    min_touch_points:
        At least this many object points must lie within the touch threshold of the hand
        (3): one mislabelled point does not make a touch.
    search_radius_m:
        While in contact, the next frame's anchor is first searched in the box of this
        half-width around the last anchor (the whole cloud when that finds none). Default 40
        mm: far more than a finger moves between frames (3 mm at 30 mm/s and 10 Hz) and than
        the ring's extent around the finger (8 + 10 mm), and it cuts a full-resolution frame's
        search (10^5 object, 3 x 10^4 hand points) several times.
    neighbourhood_radius_m:
        Radius of the sphere N(i) around each anchor (section 5.2). Default 18 mm: it must hold
        the finger's footprint (8-12 mm) plus the distance the finger moves between the paired
        frames, within method.md's 15-20 mm.
    candidate_tolerance_m:
        Floor of r_c, the tolerance under which a point of N(i) has an "overlapping" point of
        N(i-1). Default 1 mm (about 1.75 point spacings of the 3D sensor at 1 m).
    candidate_tolerance_spacings:
        r_c is at least this many median point spacings of N(i-1), so that a coarser cloud (a
        reduced-resolution simulation) does not turn sensor jitter into candidates. Default 1.75
        (method.md: 1.5 to 2 spacings).
    analysis_spacing_m:
        Around a region, a cloud denser than this is thinned to one point per cube of this edge
        before the Laplacian and the posterior. Default 1 mm: at the 3D sensor's full
        resolution (0.57 mm) a 5 mm Laplacian neighbourhood holds about 240 points, four times
        what the fit needs, and the stencil's cost grows with it; 1 mm is finer than the thermal
        camera's 1.3 mm footprint at 1 m, so no temperature detail is lost. 0 disables it.
    pair_min_distance_m:
        The candidate region of frame j is found in the first later frame i whose anchor lies
        at least this far from anchor j: at 60 Hz a finger moves well under a millimetre per
        frame, and the area it uncovered would be thinner than r_c. Default 10 mm: the finger's
        half-width, so that the spot under the finger centre at j is uncovered at i.
    pair_max_gap_s:
        A pair further apart in time is not formed (the finger stopped or was lifted): 1.0 s.
    region_max_age_s:
        A paired frame whose spot is still hidden (the palm or the finger over the fresh trace,
        when the finger moves toward the side it leans to) is tried again in later frames for
        up to this long after it. Default 3 s: the trace on plastics keeps 2 K of excess after
        2 s (method.md) and its divergence is still resolved; on simulated strokes the palm
        uncovers the spot about a second later.
    anchor_fallback:
        With ``fingertip`` anchors: a touch frame whose spot never became visible in time, or
        that was never paired (the finger rested there), gets its anchor as the contact point
        (``source="anchor"``, half the confidence) instead of none. Default True: seen from
        above with the hand trailing over the trace, the hand hides it until the finger lifts;
        the fitted fingertip still says where it touched (0.3-0.7 mm on simulated strokes).
    fallback_behind_m:
        A fallback anchor is dropped when the 3D sensor, once the hand has gone, sees the
        surface farther than the points the fingertip stood on by more than this, at the same
        depth pixels: those points were part of the hand labelled object, not the work's
        surface, and the "touch" was in the air (a held-out-like recording, zigzag seen at 20
        degrees: a point 126 mm in front of the plate as the hand came down). Default 5 mm,
        three times the depth noise allowance ``surface_tolerance_m``; 0 disables the test.
    hidden_max_s, hidden_min_strength, hidden_reach_m,
    hidden_end_fraction:
        With ``fingertip`` anchors and a heat method: after a touch, frames in which the
        fingertip cannot be seen at all (no capsule fits: the knuckles or the wrist hide it
        from the 3D sensor, or its depth shadow swallows it) while the spot it was heading for
        is not visible either are followed for up to ``hidden_max_s`` (default 1 s). Their
        finger positions are predicted (between the touches around them, or onward along the
        last direction and speed), and each becomes a contact point only where the heat trace
        left there confirms it: the ridge's strength (the most negative divergence within
        ``hidden_reach_m`` of the predicted point, default 3 mm) at least ``hidden_min_strength``
        (default 0.5) of the median of the touches seen, and the temperature's excess over
        ambient there at least ``hidden_end_fraction`` (default 0.4) of the trace's just
        behind it (where the finger lifted, half the trace's heat; a patch radius beyond, none).
        Seen from 45 degrees, the hand
        leaning against the direction of travel of an arc hid the last 17 mm. 0 turns it off.
    trace_fallback:
        When a whole recording gives fewer than two contact points (no fingertip was fitted near
        the surface, or hardly ever) but the heat shows a fresh trace on the object, the
        contact path is read from the trace alone (``trace_only.py``: per depth pixel, heat that rose 1 K over the object's own
        temperature and stayed; a point per frame of first heat). Used by
        :func:`~thermoteach_app.core.estimator.source.estimate_contact_path`; default True.
    hidden_max_sigma_m:
        A hidden run that no touch closes is predicted onward by extrapolating the last
        second's anchors; its frames are kept only while the prediction's standard error
        (from the fit's residuals and its design, growing with the distance from the fitted
        span) is at most this, default 1.5 mm. A noisy track (anchors of a segmentation that
        loses the fingertip now and then) stops being followed after a few frames; a steady
        one is followed to its end. ``inf`` turns the bound off.
    region_retry_s:
        Time between two attempts at a waiting region (0.1 s: one frame at 10 Hz, a bound on
        the cost at 60 Hz).
    footprint_radius_m, min_footprint_visible:
        A region is decided only when at least ``min_footprint_visible`` of the disc of radius
        ``footprint_radius_m`` around its anchor is seen (candidate points at the cloud's
        spacing): the contact patch (5 mm radius) must have been uncovered, not just a sliver
        of it. Defaults 4 mm and 0.5; 0 disables the test (the paper's single attempt). Only with
        ``fingertip`` anchors: the ring's centroid lies 8 mm beside the contact.
    hand_margin_m:
        Candidate points closer than this to a hand point of the deciding frame are left out:
        the thermal camera's blur (1 px = 1.3 mm at 1 m) and the hand's edge carry its warmth
        onto them, which biased the ridge toward the hand by up to 1 mm where the hand trails
        over the trace. Default 3 mm (two thermal pixels); 0 keeps them.
    surface_tolerance_m:
        With depth pixels given: points of the deciding frame nearer to the sensor by more than
        this than the object point their own depth pixel saw in the region's frame
        (``surface_gate.py``) are left out of the region and of the Laplacian's support. A hand
        point labelled object stands in front of the static surface and would pass as freshly
        uncovered, warm surface. Default 1.5 mm, the touch gap (a finger nearer than that
        touches) and the classical segmentation's own "raised" limit; 0 keeps them.
    min_candidate_points:
        Fewer candidate points than this: no contact for that frame (5).
    prior_sigma_m:
        Standard deviation of the Gaussian prior in the distance to anchor j (section 5.3);
        None (default) takes the anchor method's own: 3 mm for ``fingertip`` (the capsule's
        foot lies within 0.3-0.7 mm of the true contact on simulated strokes from every
        viewpoint; a real fingertip is no exact capsule, and 3 mm leaves the heat trace the
        say within the contact's radius), 8 mm for ``ring`` (its bias from the occlusion
        shadow is 8 to 9 mm in the simulated cell and 9 mm in the paper's Table 2, method 1;
        method.md's 5 mm pulled the contact points 0.5 mm toward the anchor's side).
    prior_weight, likelihood_weight:
        w1 and w2 of Eq. 1. Defaults 0.4 and 0.6: on plastics the trace lasts several seconds
        and the likelihood is informative (method.md: w1 0.3 to 0.5; raise w1 on metals).
    likelihood_sharpness:
        The likelihood is ``exp(-s * z)`` normalised over the region, with z the divergence's
        robust z-score (median, 1.4826 MAD) in the region (``+z`` of the temperature for method 2).
        Default 3: a point two spreads below the median is 400 times likelier than the median
        one, so that the likelihood can outweigh the prior's spread over 5 mm but not the
        noise of single points.
    laplacian_radius_m:
        Radius of the neighbourhood of the surface Laplacian. Default 5 mm: the trace's width
        sigma0 is 3 to 5 mm, and method.md measured a 5 mm radius to keep 96 % (degree 2) of
        a 5 mm source's peak; larger radii smooth the ridge.
    laplacian_method, laplacian_degree:
        Passed to :func:`thermoteach_app.core.estimator.surface_laplacian`: ``"gfdm"`` of degree
        2 (exact for quadratics, the least noisy; degree 4 resolves sharper peaks but amplifies
        the 0.05 K camera noise).
    cooling_window_s:
        Method ``spatiotemporal``: the cooling rate of a candidate point is the least-squares
        slope of its temperature over this long after frame i, and its divergence the mean of
        the region's Laplacian over the same frames (the same stencil applied to each frame's
        temperatures of the same pixels). Default 1 s: 11 frames at 10 Hz (the slope's noise
        falls as n^-1.5, the mean's as n^-0.5), still within the steep part of the decay (-1 to
        -2 K/s on plastics in the first second). It is also the method's latency.
    cooling_min_samples:
        Fewer tracked samples than this leaves the point's cooling rate unknown (z = 0): 3.
    cooling_weight:
        Weight of the cooling-rate z-score against the divergence's in the combined score of
        ``spatiotemporal``. Default 1: both are noisy estimates of the same heat flow.
    refine_radius_m:
        Eq. 2's argmax is refined to the posterior-weighted mean of the candidate points within
        this radius of it (0: the argmax point itself, the paper's literal reading). Default
        4 mm: within the trace's width sigma0 (3 to 5 mm), where the posterior is still near its
        peak; on simulated lines it halved the lateral scatter (1.0 to 0.5 mm) against the bare
        argmax, whose point jumps with the likelihood's noise.
    heat_refines:
        ``"lateral"`` (default, ours): the heat trace's posterior moves the contact point away
        from the anchor only across the direction of travel; along it the anchor stays
        (a moving finger's trace is a ridge along its track: the most diverging part lags the
        finger by about a contact radius and wanders with the pressure; the fingertip anchor
        is measured in the frame itself). ``"both"``: Eq. 2's point itself (the paper).
        Without a direction of travel (the finger rests) both are the same.
    lateral_slab_m:
        With ``heat_refines="lateral"`` and method ``spatiotemporal``: the across-track offset is the vertex of a parabola
        through the log-likelihood of the region's points in a slab this wide along the track
        at the anchor (:func:`~thermoteach_app.core.estimator.pipeline.ridge_vertex`), robust to
        a region the hand still cuts on one side. Default 6 mm: about the contact patch's
        length, over which the ridge is straight. 0: the posterior point's offset.
    heat_max_offset_m:
        With ``fingertip`` anchors and ``heat_refines="lateral"``: a heat point farther than
        this from its frame's anchor (across the track; anywhere while the finger rests) is not
        that frame's trace, and the anchor is the contact point. The fingertip anchor lies within
        0.3-0.7 mm of the contact and the finger heats the surface within its contact patch
        (``footprint_radius_m``, 4 mm); beyond it the posterior's additive mixture (Eq. 1) lets
        the likelihood's noise win where the prior is nil: at a stroke's first touch, whose trace
        is a few hundredths of a kelvin warm, an ambient point 14 mm away won. Default 4 mm, the
        footprint radius; 0 disables the bound.
    anchor_sigma_m, anchor_sigma_grazing_m, heat_sigma_m:
        With ``fingertip`` anchors and ``heat_refines="lateral"``: the standard uncertainties of
        the two measurements of the contact across the track, the anchor's (the fitted
        fingertip's foot, measured in the frame) and the heat trace's (the offset of the
        posterior point or the ridge's vertex from the anchor). The contact point is their
        inverse-variance weighted mean: the anchor moved by the heat's offset times
        ``sigma_a**2 / (sigma_a**2 + heat_sigma_m**2)``. A predicted anchor (the hand hides the
        finger) is not a measurement and takes the heat's whole offset, as a ``ring`` anchor
        does. The anchor's sigma depends on the view: ``sigma_a = anchor_sigma_grazing_m +
        (anchor_sigma_m - anchor_sigma_grazing_m) cos^2(theta)``, theta between the 3D sensor's
        line of sight to the anchor and the surface normal. Seen along the normal the finger
        hides its own contact (the anchor is the foot of a tip fitted from above); at a slant
        the tip's underside and the surface beside it show. Defaults 1.0 mm along the normal,
        0.06 mm grazing (0.40 mm at the simulated cell's 53 degrees, the value tuned on its
        stroke corpus before), and for ``heat_sigma_m=None`` 1.0 mm for one frame's posterior
        and 0.5 mm for ``spatiotemporal``'s ridge vertex over the cooling window. Measured frame
        by frame on held-out-like recordings (the 3D sensor 1 m away, 0-30 degrees from the
        normal, 20 fps, a rigid fingertip; docs/results.md): the anchor's lateral error (mean
        0.39-0.64 mm, partly a steady 0.2-0.3 mm offset) is as large as divergence's
        (0.28-0.71 mm) and larger than spatiotemporal's (0.09-0.37 mm), and the two hardly
        correlate (-0.17 to 0.24): the error is least with heat weights 0.5-0.7 and 0.7-1.0
        there, 0.14 and 0.39 on the 53-degree cell. The capsule fit's formal covariance
        (0.1-0.2 mm) does not track the anchor's error (correlation 0.06-0.30) and is not used.
        A real finger's pad deforms; on a real cell both sigmas should be measured
        (``bench/bench_stroke_corpus.py --set``).
        ``heat_sigma_m=0``: the heat's offset whole (the estimator before this fusion);
        ``anchor_sigma_m=0``: the anchor alone.
    travel_chord_m:
        The direction of travel at frame j is the chord between the anchors before and after
        j that lie at least this far from anchor j. Default 3 mm: ten times the anchor's
        scatter (0.3 mm), a tenth of a second at 30 mm/s.
    smooth_track:
        Method ``spatiotemporal`` only: smooth the sequence of contact points along the
        anchors' motion (``smoothing.py``: the contact point's offset from its frame's anchor
        is a slowly drifting random walk observed with the posterior's scatter; a fixed-lag
        Rauch-Tung-Striebel smoother). Default False. The model is made for an anchor with a
        large steady bias and little scatter (the ``ring``'s centroid, 8-9 mm beside the
        finger): it keeps each frame's anchor and averages the offset. A fingertip anchor seen
        near the surface normal scatters by 0.5-1 mm from frame to frame, and the smoother puts
        that scatter back into every point, where the frame's own fusion of the anchor and the
        time-averaged ridge weighs it down. Held-out-like recordings seen 0-25 degrees off the
        normal (classical labels, nine recordings): mean deviation 0.22 mm unsmoothed against
        0.34 mm smoothed (an arc at 15 degrees: 0.23 against 0.53 mm), and spatiotemporal at
        least 20 % better than divergence on eight of the nine unsmoothed (19 % on the ninth),
        on four smoothed. On the simulated cell's 53 degrees (line experiment, seeds 300-309)
        smoothing gains 0.01 mm (0.157 against 0.169 mm). With the fingertip anchor the offset is across the track
        only, so the step-length std is the same either way; the unsmoothed method's latency
        is the cooling window alone (1 s, not 1.5 s).
    track_drift_m2_s:
        q of that model, the variance growth of the offset per second. Default 1e-6 m^2/s
        (1 mm after 1 s): the anchor's occlusion bias is set by the finger's pose relative to
        the sensor's line of sight, which changes slowly on a straight stroke but by millimetres
        per second on arcs and at corners. 1e-7 made lines more regular (step std 0.4 against
        0.6 mm) but arcs on the cylinder worse than no smoothing (mean deviation 0.59 against
        0.49 mm); 1e-6 leaves arcs unchanged (0.50) and still halves the lines' step std.
    track_noise_m:
        sigma_v of that model, the scatter of one contact point per coordinate. Default 0.5 mm:
        the lateral scatter of the posterior means measured on simulated lines (0.4-0.5 mm).
        The offset is then averaged over about sqrt(sigma_v^2 / q) = 0.5 s of points.
    track_lag_s:
        A smoothed point is released once the track holds points this much later. Default
        0.5 s (about sqrt(sigma_v^2 / q)): on simulated lines and arcs as good as 1 s. It adds
        to the method's latency.
    track_history_s:
        Points up to this much earlier take part in smoothing a point. Default 2 s (about
        4 sqrt(sigma_v^2 / q)): older points weigh under e^-4; bounds the cost on long strokes.
        Points more than ``pair_max_gap_s`` apart in time start a new track (a lift).
    numba_threads:
        Threads of numba's pool while the estimator's compiled kernels run (the caller's
        setting is restored after each step); 0 leaves numba's default (one per core). Default
        1: the kernels are small (a region of 10^3 points, about 3 ms); a pool of threads waits
        for busy cores and took 50-60 ms per region on 2 loaded cores.
    normal_radius_m:
        Radius of the PCA that gives a contact point's surface normal. Default 6 mm: many
        points (about 350 at 0.57 mm spacing) on a locally flat patch.
    confidence_radius_m:
        The confidence of a contact point is the share of the normalised posterior within this
        distance of it. Default 3 mm: about the finger's contact radius.
    """

    method: str = "divergence"
    anchor_method: str = "fingertip"
    touch_gap_m: float = 0.0015
    touch_start_gap_m: float = 0.00075
    finger_radius_bounds_m: tuple[float, float] = (0.004, 0.014)
    ring_inner_m: float = 0.003
    ring_outer_m: float = 0.010
    touch_threshold_m: float = 0.005
    min_ring_points: int = 10
    ring_link_m: float = 0.004
    min_touch_points: int = 3
    search_radius_m: float = 0.04
    neighbourhood_radius_m: float = 0.018
    candidate_tolerance_m: float = 0.001
    candidate_tolerance_spacings: float = 1.75
    analysis_spacing_m: float = 0.001
    pair_min_distance_m: float = 0.010
    pair_max_gap_s: float = 1.0
    region_max_age_s: float = 3.0
    region_retry_s: float = 0.1
    anchor_fallback: bool = True
    fallback_behind_m: float = 0.005
    hidden_max_s: float = 1.0
    hidden_min_strength: float = 0.5
    hidden_reach_m: float = 0.003
    hidden_end_fraction: float = 0.4
    hidden_max_sigma_m: float = 0.0015
    trace_fallback: bool = True
    footprint_radius_m: float = 0.004
    min_footprint_visible: float = 0.5
    hand_margin_m: float = 0.003
    surface_tolerance_m: float = 0.0015
    min_candidate_points: int = 5
    prior_sigma_m: float | None = None
    prior_weight: float = 0.4
    likelihood_weight: float = 0.6
    likelihood_sharpness: float = 3.0
    laplacian_radius_m: float = 0.005
    laplacian_method: str = "gfdm"
    laplacian_degree: int = 2
    cooling_window_s: float = 1.0
    cooling_min_samples: int = 3
    cooling_weight: float = 1.0
    refine_radius_m: float = 0.004
    heat_refines: str = "lateral"
    heat_max_offset_m: float = 0.004
    anchor_sigma_m: float = 0.001
    anchor_sigma_grazing_m: float = 0.00006
    heat_sigma_m: float | None = None
    travel_chord_m: float = 0.003
    lateral_slab_m: float = 0.006
    smooth_track: bool = False
    track_drift_m2_s: float = 1e-6
    track_noise_m: float = 0.0005
    track_lag_s: float = 0.5
    track_history_s: float = 2.0
    numba_threads: int = 1
    normal_radius_m: float = 0.006
    confidence_radius_m: float = 0.003

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise ValueError(
                f"EstimatorConfig.method must be one of {', '.join(METHODS)}, got {self.method!r}"
            )
        if self.anchor_method not in ANCHOR_METHODS:
            raise ValueError(
                f"EstimatorConfig.anchor_method must be one of {', '.join(ANCHOR_METHODS)}, "
                f"got {self.anchor_method!r}"
            )
        if self.heat_refines not in ("lateral", "both"):
            raise ValueError(
                f"EstimatorConfig.heat_refines must be 'lateral' or 'both', got {self.heat_refines!r}"
            )
        lo_r, hi_r = self.finger_radius_bounds_m
        if not (0 < lo_r < hi_r):
            raise ValueError(
                f"EstimatorConfig.finger_radius_bounds_m must be (low, high) with 0 < low < high, "
                f"got {self.finger_radius_bounds_m!r}"
            )
        positive = (
            "touch_gap_m",
            "touch_start_gap_m",
            "hidden_max_sigma_m",
            "travel_chord_m",
            "region_max_age_s",
            "footprint_radius_m",
            "ring_outer_m",
            "touch_threshold_m",
            "ring_link_m",
            "search_radius_m",
            "neighbourhood_radius_m",
            "candidate_tolerance_m",
            "pair_max_gap_s",
            "likelihood_sharpness",
            "laplacian_radius_m",
            "cooling_window_s",
            "track_drift_m2_s",
            "track_noise_m",
            "normal_radius_m",
            "confidence_radius_m",
        )
        for name in positive:
            value = getattr(self, name)
            if not (isinstance(value, int | float) and value > 0):
                raise ValueError(f"EstimatorConfig.{name} must be a positive number, got {value!r}")
        if self.touch_start_gap_m > self.touch_gap_m:
            raise ValueError(
                f"EstimatorConfig.touch_start_gap_m ({self.touch_start_gap_m!r}) must not exceed "
                f"touch_gap_m ({self.touch_gap_m!r}): a touch begins below the first and ends above the second"
            )
        non_negative = (
            "ring_inner_m",
            "candidate_tolerance_spacings",
            "region_retry_s",
            "hidden_max_s",
            "hidden_min_strength",
            "hidden_reach_m",
            "hidden_end_fraction",
            "min_footprint_visible",
            "lateral_slab_m",
            "hand_margin_m",
            "surface_tolerance_m",
            "fallback_behind_m",
            "heat_max_offset_m",
            "anchor_sigma_m",
            "anchor_sigma_grazing_m",
            "analysis_spacing_m",
            "pair_min_distance_m",
            "prior_weight",
            "likelihood_weight",
            "cooling_weight",
            "refine_radius_m",
            "track_lag_s",
            "track_history_s",
        )
        for name in non_negative:
            value = getattr(self, name)
            if not (isinstance(value, int | float) and value >= 0):
                raise ValueError(f"EstimatorConfig.{name} must be a non-negative number, got {value!r}")
        if self.heat_sigma_m is not None and not (
            isinstance(self.heat_sigma_m, int | float) and self.heat_sigma_m >= 0
        ):
            raise ValueError(
                f"EstimatorConfig.heat_sigma_m must be a non-negative number or None, got {self.heat_sigma_m!r}"
            )
        if self.anchor_sigma_m == 0 and self.effective_heat_sigma_m == 0:
            raise ValueError(
                "EstimatorConfig.anchor_sigma_m and heat_sigma_m are both 0: "
                "the fusion of anchor and heat is undefined"
            )
        if self.prior_sigma_m is not None and not (
            isinstance(self.prior_sigma_m, int | float) and self.prior_sigma_m > 0
        ):
            raise ValueError(
                f"EstimatorConfig.prior_sigma_m must be a positive number or None, got {self.prior_sigma_m!r}"
            )
        if self.ring_inner_m >= self.ring_outer_m:
            raise ValueError(
                f"EstimatorConfig.ring_inner_m ({self.ring_inner_m}) must be below ring_outer_m ({self.ring_outer_m})"
            )
        if self.prior_weight + self.likelihood_weight <= 0:
            raise ValueError("EstimatorConfig.prior_weight + likelihood_weight must be positive")
        for name in (
            "min_ring_points",
            "min_touch_points",
            "min_candidate_points",
            "cooling_min_samples",
            "laplacian_degree",
        ):
            value = getattr(self, name)
            if not (isinstance(value, int) and not isinstance(value, bool) and value >= 1):
                raise ValueError(f"EstimatorConfig.{name} must be a positive integer, got {value!r}")
        if not isinstance(self.anchor_fallback, bool):
            raise ValueError(
                f"EstimatorConfig.anchor_fallback must be true or false, got {self.anchor_fallback!r}"
            )
        if not isinstance(self.smooth_track, bool):
            raise ValueError(f"EstimatorConfig.smooth_track must be true or false, got {self.smooth_track!r}")
        if not (
            isinstance(self.numba_threads, int)
            and not isinstance(self.numba_threads, bool)
            and self.numba_threads >= 0
        ):
            raise ValueError(
                f"EstimatorConfig.numba_threads must be a non-negative integer, got {self.numba_threads!r}"
            )
        if self.cooling_min_samples < 2:
            raise ValueError(
                "EstimatorConfig.cooling_min_samples must be at least 2 (a slope needs two samples)"
            )

    @property
    def effective_prior_sigma_m(self) -> float:
        """The prior's standard deviation in metres (``prior_sigma_m`` or the anchor method's own)."""
        if self.prior_sigma_m is not None:
            return float(self.prior_sigma_m)
        return 0.003 if self.anchor_method == "fingertip" else 0.008

    @property
    def effective_heat_sigma_m(self) -> float:
        """The heat point's lateral sigma in metres: ``heat_sigma_m``, or the method's own.

        0.5 mm for ``spatiotemporal``'s ridge over the cooling window, 1.0 mm for one frame's
        posterior.
        """
        if self.heat_sigma_m is not None:
            return float(self.heat_sigma_m)
        return 0.0005 if self.method == "spatiotemporal" else 0.001

    def replace(self, **changes: Any) -> EstimatorConfig:
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """The parameters as a JSON-serializable dict (written into the contact path)."""
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> EstimatorConfig:
        """Build from a dict such as :meth:`to_dict` wrote; unknown keys are an error naming them."""
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(d) - known)
        if unknown:
            raise ValueError(f"EstimatorConfig: unknown parameter(s) {', '.join(unknown)}")
        kw = dict(d)
        if "finger_radius_bounds_m" in kw and isinstance(kw["finger_radius_bounds_m"], list):
            kw["finger_radius_bounds_m"] = tuple(kw["finger_radius_bounds_m"])
        return cls(**kw)
