"""The suite's moving-obstacle part (issue 21): its targets and its table.

The targets: with people crossing up to 0.6 m/s, reach at least 95% of the
reachable goals, no contact while the robot moves, and no contact at all with
people slower than 0.4 m/s (the scenes' speed band is their fastest person's).
"""

from __future__ import annotations

REACH_TARGET = 0.95


def _cells(rows: list[dict]) -> list[dict]:
    return [r for r in rows if r.get("moving")]


def targets(rows: list[dict], tag: str = "") -> list[dict]:
    """The moving-obstacle targets of one variant's summary rows (none without)."""
    cells = _cells(rows)
    if not cells:
        return []
    n = sum(r["moving"]["reachable_scenes"] for r in cells)
    hit = sum((r["moving"]["reach_rate_reachable"] or 0.0) * r["moving"]["reachable_scenes"]
              for r in cells)
    moving = sum(r["moving"]["contacts_moving"] for r in cells)
    slow = [r["by_speed_band"]["<0.4"] for r in cells if "<0.4" in r["by_speed_band"]]
    slow_contacts = sum(b["contacts_moving"] + b["contacts_standing"] for b in slow)
    out = [{"target": f"moving obstacles up to 0.6 m/s: reach >= {REACH_TARGET:.0%} of "
                      f"reachable goals (issue 21){tag}",
            "measured": f"{hit / n:.1%} of {n}" if n else "no reachable scene",
            "met": hit / n >= REACH_TARGET if n else None},
           {"target": f"moving obstacles: zero contacts while the robot moves "
                      f"(issue 21){tag}",
            "measured": f"{moving} contacts", "met": moving == 0}]
    if slow:
        out.append({"target": f"moving obstacles below 0.4 m/s: no contact at all "
                              f"(issue 21){tag}",
                    "measured": f"{slow_contacts} contacts in "
                                f"{sum(b['scenes'] for b in slow)} scenes",
                    "met": slow_contacts == 0})
    return out


def _fmt(v, spec: str) -> str:
    return "-" if v is None else format(v, spec)


def section(summary: list[dict]) -> list[str]:
    """The table of contacts with moving obstacles by speed band."""
    cells = _cells(summary)
    if not cells:
        return []
    lines = ["", "### Moving obstacles", "",
             "Contacts with moving obstacles (each coming into contact counted once), "
             "while the robot moved and while it stood still, by the scenes' speed "
             "band (their fastest person's).", "",
             "| variant | family | K | band | scenes | reachable | reach (reachable) "
             "| contacts moving | contacts standing | median T/T_lb |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in cells:
        for band, b in [("all", r["moving"]), *r["by_speed_band"].items()]:
            lines.append(
                f"| {r['variant']} | {r['family']} | {r['k']} | {band} | {b['scenes']} "
                f"| {b['reachable_scenes']} | {_fmt(b['reach_rate_reachable'], '.1%')} "
                f"| {b['contacts_moving']} | {b['contacts_standing']} "
                f"| {_fmt(b['median_time_ratio'], '.2f')} |")
    return lines
