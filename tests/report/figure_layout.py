"""Looking at the report's matplotlib figures as drawn: :func:`capture_figures` keeps every
figure :mod:`fprlog.report.plots` renders, :func:`layout_problems` says what is wrong with
one's layout (a legend outside its figure or over an axes, a collapsed axes)."""

from __future__ import annotations

from fprlog.report import plots


def capture_figures(monkeypatch) -> list:
    """The figures the report renders, kept as they are turned into data URIs."""
    figs = []
    original = plots.to_data_uri

    def keep(fig, fmt="png"):
        uri = original(fig, fmt)
        figs.append(fig)
        return uri

    monkeypatch.setattr(plots, "to_data_uri", keep)
    return figs


def _inside(inner, outer, tol: float = 1.0) -> bool:
    return (inner.x0 >= outer.x0 - tol and inner.y0 >= outer.y0 - tol
            and inner.x1 <= outer.x1 + tol and inner.y1 <= outer.y1 + tol)


def _overlap(a, b, tol: float = 1.0) -> bool:
    return a.x0 < b.x1 - tol and b.x0 < a.x1 - tol and a.y0 < b.y1 - tol and b.y0 < a.y1 - tol


def layout_problems(fig) -> list[str]:
    """What is wrong with a drawn figure's layout: a legend (figure or axes legend) out of
    the figure, an axes legend out of its axes, a legend over another axes, a collapsed
    axes."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    renderer = FigureCanvasAgg(fig).get_renderer()
    fig.draw(renderer)                          # the layout as saved (same dpi)
    title = fig.get_suptitle() or next((a.get_title() for a in fig.axes if a.get_title()), "?")
    axes = [a for a in fig.axes if a.get_visible()]
    out = [f"{title}: axes collapsed to {a.bbox.width:.0f} x {a.bbox.height:.0f} px"
           for a in axes if a.bbox.width < 40 or a.bbox.height < 25]
    legends = [(leg, None) for leg in fig.legends]
    legends += [(a.get_legend(), a) for a in axes if a.get_legend() is not None]
    for leg, owner in legends:
        box = leg.get_window_extent(renderer)
        if not _inside(box, fig.bbox):
            out.append(f"{title}: legend {box.bounds} outside the figure {fig.bbox.bounds}")
        if owner is not None and not _inside(box, owner.bbox):
            out.append(f"{title}: legend spills over its axes")
        for a in axes:
            if a is not owner and _overlap(box, a.bbox):
                out.append(f"{title}: legend over another axes")
    return out
