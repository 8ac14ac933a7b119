"""The suite's outcomes summed up: one row per (variant, family, K), and the best of
the variants scene by scene (the virtual best)."""

from __future__ import annotations

import statistics

from mmdrake.tools.bench.suite import BREAKDOWN


def _median(values):
    values = [v for v in values if v is not None]
    return statistics.median(values) if values else None


def _mean_breakdown(reached: list[dict]) -> dict | None:
    """Means over reached runs of T/T_lb, the path ratio and each breakdown term
    (means, unlike medians, add up: ratio = path + the terms)."""
    runs = [o for o in reached if o.get("breakdown") and o.get("path_ratio") is not None
            and o.get("ratio") is not None]
    if not runs:
        return None
    out = {"runs": len(runs),
           "ratio": statistics.fmean(o["ratio"] for o in runs),
           "path": statistics.fmean(o["path_ratio"] for o in runs)}
    for key, _ in BREAKDOWN:
        out[key] = statistics.fmean(o["breakdown"][key] for o in runs)
    return out


def _cell(variant: str, family: str, k: int, runs: list[dict]) -> dict:
    """The summary row of one (variant, family, K) cell."""
    reached = [o for o in runs if o["status"] == "reached"]
    ratios = [o["ratio"] for o in reached if o["ratio"] is not None]
    route_ratios = [o["route_ratio"] for o in reached if o.get("route_ratio") is not None]
    clear = [o["min_clearance"] for o in runs if o["min_clearance"] is not None]
    self_clear = [o["min_self_clearance"] for o in runs
                  if o.get("min_self_clearance") is not None]
    fail = [o["failure"] for o in runs]
    possible = [o for o in runs if o["reachable"]]
    return {
        "variant": variant, "family": family, "k": k, "scenes": len(runs),
        "reached": len(reached), "reach_rate": len(reached) / len(runs),
        "reachable_scenes": len(possible),
        "reach_rate_reachable": (sum(o["status"] == "reached" for o in possible)
                                 / len(possible)) if possible else None,
        "success": sum(not (o["collided"] or o.get("self_contact")) for o in reached),
        "collisions": sum(o["collided"] for o in runs),
        "self_contacts": sum(bool(o.get("self_contact")) for o in runs),
        "stuck": fail.count("stuck"), "timeout": fail.count("timeout"),
        "unreachable": fail.count("unreachable"), "errors": fail.count("error"),
        "median_time_ratio": statistics.median(ratios) if ratios else None,
        "median_route_ratio": statistics.median(route_ratios) if route_ratios else None,
        "median_steer_bound_ratio": _median(o.get("steer_ratio") for o in reached),
        "median_path_ratio": _median(o.get("path_ratio") for o in reached),
        "median_steer_saturated_s": _median(o.get("steer_saturated_s") for o in reached),
        "breakdown": _mean_breakdown(reached),
        "min_clearance": min(clear) if clear else None,
        "min_self_clearance": min(self_clear) if self_clear else None,
        "median_wall_s": statistics.median(o["wall_time"] for o in runs),
        **_timing(runs),
        **_moving(runs),
    }


def _moving(runs: list[dict]) -> dict:
    """With moving obstacles: the contacts with them while the robot moved and
    while it stood still, in all and by the scenes' speed band (`people`)."""
    if not any(o.get("speed_band") for o in runs):
        return {}

    def counts(group: list[dict]) -> dict:
        possible = [o for o in group if o["reachable"]]
        return {
            "scenes": len(group), "reachable_scenes": len(possible),
            "reach_rate_reachable": (sum(o["status"] == "reached" for o in possible)
                                     / len(possible)) if possible else None,
            "contacts_moving": sum(o.get("moving_contacts_moving") or 0 for o in group),
            "contacts_standing": sum(o.get("moving_contacts_standing") or 0
                                     for o in group),
            "scenes_with_contact": sum(bool(o.get("moving_contacts_moving")
                                            or o.get("moving_contacts_standing"))
                                       for o in group),
            "median_time_ratio": _median(o["ratio"] for o in group
                                         if o["status"] == "reached"),
        }
    bands = sorted({o["speed_band"] for o in runs if o.get("speed_band")})
    return {"moving": counts(runs),
            "by_speed_band": {b: counts([o for o in runs if o.get("speed_band") == b])
                              for b in bands}}


def _timing(runs: list[dict]) -> dict:
    """The cell's control-step wall times and real-time factors (`suite._step_fields`)."""
    timed = [o for o in runs if o.get("step_max_s") is not None]
    rtf = [o["rtf"] for o in runs if o.get("rtf") is not None]
    return {
        "timed_runs": len(timed),
        "median_step_s": _median(o["step_median_s"] for o in timed),
        "worst_p99_step_s": max((o["step_p99_s"] for o in timed), default=None),
        "max_step_s": max((o["step_max_s"] for o in timed), default=None),
        "steps_over_period": sum(o["steps_over_period"] for o in timed),
        "median_rtf": _median(rtf),
        "min_rtf": min(rtf, default=None),
    }


def summarize(outcomes: list[dict]) -> list[dict]:
    """One row per (family, K, variant): counts, rates, median T/T_lb, min clearance."""
    groups: dict[tuple, list] = {}
    for o in outcomes:
        groups.setdefault((o["variant"], o["family"], o["k"]), []).append(o)
    # Variants side by side: rows ordered by family, then K, then variant.
    order = {key: i for i, key in enumerate(dict.fromkeys(o["variant"] for o in outcomes))}
    forder = {key: i for i, key in enumerate(dict.fromkeys(o["family"] for o in outcomes))}
    cells = sorted(groups.items(), key=lambda g: (forder[g[0][1]], g[0][2], order[g[0][0]]))
    return [_cell(variant, family, k, runs) for (variant, family, k), runs in cells]


def envelope(outcomes: list[dict]) -> list[dict]:
    """Per (family, K) with two or more variants: the best of them scene by scene,
    over the reachable scenes. This is the virtual best (what a selector that knew
    each scene's fastest variant would get), an upper bound on what choosing among
    these variants per task can give: how many scenes some variant reaches, the
    median over those of the least T/T_lb, and how often each variant is the
    fastest (ties go to the first listed)."""
    variants = list(dict.fromkeys(o["variant"] for o in outcomes))
    if len(variants) < 2:
        return []
    cells: dict[tuple, dict] = {}
    for o in outcomes:
        if o["reachable"]:
            cells.setdefault((o["family"], o["k"]), {}).setdefault(
                o["seed"], {})[o["variant"]] = o
    rows = []
    for (family, k), by_seed in cells.items():
        best, fastest = [], dict.fromkeys(variants, 0)
        for runs in by_seed.values():
            ratios = [(runs[v]["ratio"], v) for v in variants if v in runs
                      and runs[v]["status"] == "reached" and runs[v]["ratio"] is not None]
            if ratios:
                ratio, winner = min(ratios, key=lambda rv: rv[0])
                best.append(ratio)
                fastest[winner] += 1
        rows.append({"family": family, "k": k, "variants": variants,
                     "reachable_scenes": len(by_seed), "reached": len(best),
                     "median_time_ratio": _median(best), "fastest": fastest})
    return rows
