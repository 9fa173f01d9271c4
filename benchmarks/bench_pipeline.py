"""End-to-end pipeline latency per 640x480 frame, per stage (issue 8's benchmark)."""

from __future__ import annotations

from _common import parse_out, peak_rss_mb, write
from transgrasp.bench import run_bench


def main() -> None:
    out = parse_out("pipeline")
    result = run_bench(n_frames=3, repeats=2)
    result["peak_rss_mb"] = round(peak_rss_mb(), 1)
    result["target_total_s"] = 1.0
    result["meets_target"] = result["median_s"]["total"] <= 1.0
    write(out, result)


if __name__ == "__main__":
    main()
