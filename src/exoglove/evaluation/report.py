"""One self-contained HTML report: Table I for healthy / impaired / assisted (the paper's success rate,
the lift-phase success rate and the zero-action and static floors beside each), the recovery ratios
with their validity beside the paper's, figures, videos, configuration, package versions and compute.
Images and videos are embedded as data URIs; a script in the page records whether each one loaded
(``#media-check``, a hidden element read by the headless-browser test)."""

from __future__ import annotations

import base64
import html
import json
from pathlib import Path

from exoglove.evaluation.recovery import describe_recovery, percent, zero_action_floor
from exoglove.files import write_text

#: The paper's Table I (healthy success rates after 26M steps) and its recovery ratio.
PAPER_SUCCESS = {"002_master_chef_can": 0.89, "004_sugar_box": 0.976, "005_tomato_soup_can": 0.938}
PAPER_RECOVERY = 0.905

_MEDIA_CHECK = """
<script>
window.addEventListener('load', () => {
  const images = [...document.images];
  const videos = [...document.querySelectorAll('video')];
  const report = () => {
    const result = {
      images: images.length, images_loaded: images.filter(i => i.complete && i.naturalWidth > 0).length,
      videos: videos.length, videos_loaded: videos.filter(v => v.readyState >= 2 && v.videoWidth > 0).length};
    document.getElementById('media-check').textContent = JSON.stringify(result);
  };
  Promise.all(videos.map(v => v.readyState >= 2 ? null : new Promise(done => {
    v.addEventListener('loadeddata', done, {once: true}); v.addEventListener('error', done, {once: true});
  }))).then(report);
  report();
});
</script>
"""


def _data_uri(path: Path, mime: str) -> str:
    return f"data:{mime};base64,{base64.b64encode(Path(path).read_bytes()).decode()}"


def _rate(rate: dict) -> str:
    return percent(rate["mean"]) if rate["std"] is None else f"{percent(rate['mean'])} ± {percent(rate['std'])}"


def _success_table(objects: dict[str, dict], designs: dict[str, str]) -> str:
    rows = []
    for name, result in objects.items():
        for condition, summary in result["conditions"].items():
            paper = _percent_or_dash(PAPER_SUCCESS.get(name)) if condition == "healthy" else ""
            rows.append(f"<tr><td>{html.escape(name)}</td><td>{condition}</td><td>{_rate(summary['success_rate'])}</td>"
                        f"<td>{zero_action_floor(summary['floors'], 'success_rate')}</td><td>{percent(summary['floors']['static'])}</td>"
                        f"<td>{_rate(summary['lift_success_rate'])}</td><td>{zero_action_floor(summary['floors'], 'lift_success_rate')}</td>"
                        + "".join(f"<td>{_rate(summary[m])} (zero action {zero_action_floor(summary['floors'], m)})</td>"
                                  for m in ("success_rate_1cm", "lift_success_rate_1cm"))
                        + f"<td>{paper}</td></tr>")
        if result.get("recovery"):
            rows.append(f"<tr><td>{html.escape(name)}</td><td colspan='9'>{html.escape(describe_recovery(result['recovery']))}"
                        "</td></tr>")
        if name in designs:
            rows.append(f"<tr><td>{html.escape(name)}</td><td colspan='9'>glove: {html.escape(designs[name])}</td></tr>")
    return ("<table><tr><th>object</th><th>condition</th><th>success (paper)</th><th>zero-action floor</th>"
            "<th>static floor</th><th>lift-phase success</th><th>zero-action floor (lift)</th><th>success at 1 cm</th>"
            "<th>lift-phase success at 1 cm</th><th>paper (healthy)</th></tr>"
            + "".join(rows) + "</table>")


def _percent_or_dash(value: float | None) -> str:
    return "–" if value is None else percent(value)


def _recovery_paragraph(recovery: dict) -> str:
    paper = percent(recovery["paper"]["success_rate"]) if recovery["valid"] else "not valid yet"
    verdict = ("" if recovery["valid"] else
               f"<p class='warning'><b>The recovery ratio is not valid yet</b>: {html.escape(recovery['reason'])}. "
               "A ratio of success rates only measures the glove when the healthy hand clearly does better than "
               "doing nothing and than the impaired hand.</p>")
    return (f"{verdict}<p>Mean recovery over the objects: {html.escape(describe_recovery(recovery))}. "
            f"Paper ratio (assisted / healthy) here: <b>{paper}</b>; the paper reports {percent(PAPER_RECOVERY)}. "
            "Normalised ratio = (assisted − impaired) / (healthy − impaired): the share of the lost function "
            "the glove gives back.</p>")


def write_report(path: Path, results: dict, figures: dict[str, Path], videos: dict[str, Path],
                 config: dict, provenance: dict, small_budget: bool) -> Path:
    """Write the report to ``path`` (atomically) and return it."""
    budget_note = ("<p class='warning'><b>Small budget.</b> These policies were trained for a few thousand to "
                   "tens of thousands of environment steps, not the paper's 26 million: the numbers show that the "
                   "pipeline runs end to end, not what the method reaches.</p>") if small_budget else ""
    if results.get("from_models"):
        left_out = ", ".join(results["objects_without_models"]) or "none"
        budget_note += (f"<p class='warning'><b>From committed models.</b> The policies are those in "
                        f"{html.escape(results['from_models'])}/ (not trained by this run; env steps are their training's); "
                        f"every number below was evaluated again. Objects of the configuration without a committed "
                        f"model, left out: {html.escape(left_out)}.</p>")
    stages = "".join(f"<tr><td>{html.escape(n)}</td><td>{s.get('env_steps', 0)}</td><td>{s.get('wall_clock_s', 0):.1f}</td>"
                     f"<td>{'skipped (unchanged)' if s.get('skipped') else 'ran'}</td></tr>"
                     for n, s in results["stages"].items())
    figure_html = "".join(f"<figure><img src='{_data_uri(p, 'image/png')}' alt='{html.escape(n)}'>"
                          f"<figcaption>{html.escape(n)}</figcaption></figure>" for n, p in figures.items())
    video_html = "".join(f"<figure><video controls muted loop autoplay src='{_data_uri(p, 'video/webm')}'></video>"
                         f"<figcaption>{html.escape(n)}</figcaption></figure>" for n, p in videos.items())
    body = f"""<!doctype html><html><head><meta charset="utf-8"><title>exoglove report: {html.escape(results['name'])}</title>
<style>body{{font-family:sans-serif;max-width:1100px;margin:auto;padding:1em}} table{{border-collapse:collapse}}
td,th{{border:1px solid #999;padding:4px 8px}} figure{{display:inline-block;margin:8px}} img,video{{max-width:520px}}
.warning{{background:#fff3cd;padding:8px}} pre{{background:#f4f4f4;padding:8px;overflow:auto}}</style></head><body>
<h1>exoglove report: {html.escape(results['name'])}</h1>{budget_note}
<h2>Success rates (the paper's Table I), {results['trials']} trials per condition</h2>
<p>Success (paper): share of steps with the object's centre of mass within 2.5 cm of the reference. Lift-phase
success: the same test over only the steps where the reference object has left its 2.5 cm start ball (an object
left on the table scores the static floor on the paper's metric and 0 here). Zero-action floor: the same trials
with action 0 (for <i>assisted</i>: the glove idle, no pull). Static floor: an object that never moves. At 1 cm:
the same rates at the threshold of TCDM and ViViDex.</p>
{_success_table(results['objects'], results['glove_designs'])}{_recovery_paragraph(results['recovery'])}
<p>Impairment: {html.escape(str(results['impairment']))}.</p>
<h2>Figures</h2>{figure_html}<h2>Videos</h2>{video_html}
<h2>Compute</h2><table><tr><th>stage</th><th>env steps</th><th>wall-clock (s)</th><th></th></tr>{stages}</table>
<h2>Configuration</h2><pre>{html.escape(json.dumps(config, indent=2))}</pre>
<h2>Versions and machine</h2><pre>{html.escape(json.dumps(provenance, indent=2))}</pre>
<pre id="media-check" hidden>pending</pre>{_MEDIA_CHECK}</body></html>"""
    return write_text(path, body)
