"""One self-contained HTML report: Table I for healthy / impaired / assisted, the recovery ratio beside
the paper's, figures, videos, configuration, package versions and compute. Images and videos are
embedded as data URIs; a script in the page records whether each one loaded (``#media-check``)."""

from __future__ import annotations

import base64
import html
import json
from pathlib import Path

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


def _percent(value: float | None) -> str:
    return "–" if value is None else f"{100 * value:.1f}%"


def _success_table(objects: dict[str, dict]) -> str:
    rows = []
    for name, result in objects.items():
        cells = []
        for condition in ("healthy", "impaired", "assisted"):
            rate = result["conditions"].get(condition, {}).get("success_rate")
            cells.append("<td>–</td>" if rate is None else f"<td>{_percent(rate['mean'])} ± {_percent(rate['std'])}</td>")
        rows.append(f"<tr><td>{html.escape(name)}</td>{''.join(cells)}<td>{_percent(result.get('recovery_ratio'))}</td>"
                    f"<td>{_percent(PAPER_SUCCESS.get(name))}</td></tr>")
    return ("<table><tr><th>object</th><th>healthy</th><th>impaired</th><th>assisted</th><th>recovery</th>"
            "<th>paper (healthy)</th></tr>" + "".join(rows) + "</table>")


def write_report(path: Path, results: dict, figures: dict[str, Path], videos: dict[str, Path],
                 config: dict, provenance: dict, small_budget: bool) -> Path:
    """Write the report to ``path`` (atomically) and return it."""
    budget_note = ("<p class='warning'><b>Small budget.</b> These policies were trained for a few thousand to "
                   "tens of thousands of environment steps, not the paper's 26 million: the numbers show that the "
                   "pipeline runs end to end, not what the method reaches.</p>") if small_budget else ""
    stages = "".join(f"<tr><td>{html.escape(n)}</td><td>{s.get('env_steps', 0)}</td><td>{s.get('wall_clock_s', 0):.1f}</td>"
                     f"<td>{'skipped (unchanged)' if s.get('skipped') else 'ran'}</td></tr>"
                     for n, s in results["stages"].items())
    figure_html = "".join(f"<figure><img src='{_data_uri(p, 'image/png')}' alt='{html.escape(n)}'>"
                          f"<figcaption>{html.escape(n)}</figcaption></figure>" for n, p in figures.items())
    video_html = "".join(f"<figure><video controls muted loop autoplay src='{_data_uri(p, 'video/webm')}'></video>"
                         f"<figcaption>{html.escape(n)}</figcaption></figure>" for n, p in videos.items())
    recovery = results.get("recovery_ratio")
    body = f"""<!doctype html><html><head><meta charset="utf-8"><title>exoglove report: {html.escape(results['name'])}</title>
<style>body{{font-family:sans-serif;max-width:1100px;margin:auto;padding:1em}} table{{border-collapse:collapse}}
td,th{{border:1px solid #999;padding:4px 8px}} figure{{display:inline-block;margin:8px}} img,video{{max-width:520px}}
.warning{{background:#fff3cd;padding:8px}} pre{{background:#f4f4f4;padding:8px;overflow:auto}}</style></head><body>
<h1>exoglove report: {html.escape(results['name'])}</h1>{budget_note}
<h2>Success rates (the paper's Table I), {results['trials']} trials per condition</h2>{_success_table(results['objects'])}
<p>Mean recovery ratio (assisted / healthy): <b>{_percent(recovery)}</b>; the paper reports {_percent(PAPER_RECOVERY)}.
Impairment: {html.escape(str(results['impairment']))}.</p>
<h2>Figures</h2>{figure_html}<h2>Videos</h2>{video_html}
<h2>Compute</h2><table><tr><th>stage</th><th>env steps</th><th>wall-clock (s)</th><th></th></tr>{stages}</table>
<h2>Configuration</h2><pre>{html.escape(json.dumps(config, indent=2))}</pre>
<h2>Versions and machine</h2><pre>{html.escape(json.dumps(provenance, indent=2))}</pre>
<pre id="media-check">pending</pre>{_MEDIA_CHECK}</body></html>"""
    path = Path(path)
    partial = path.with_suffix(".html.part")
    partial.write_text(body)
    partial.replace(path)
    return path
