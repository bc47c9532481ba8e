"""The ipywidgets control panel of :class:`~heartkit.viz.explorer.HandleExplorer`.

Every widget only calls one of the explorer's plain callbacks (``select``,
``move``, ``set_space``, ``set_color``, ``reset``); the explorer notifies the
panel back (``on_change``) so sliders follow the state after a space switch, a
pick on the 3D view or a reset.
"""

from __future__ import annotations


def build_panel(explorer, view):
    """An ``ipywidgets.VBox``: space dropdown, control slider, x/y/z offset sliders, colour buttons, reset, status, view.

    Args:
        explorer: the :class:`~heartkit.viz.explorer.HandleExplorer` to drive.
        view: the widget showing its plotter (the trame viewer widget).
    """
    import ipywidgets as w

    ex = explorer
    lay = w.Layout(width="340px")
    space = w.Dropdown(options=list(ex.bases), value=ex.space_name, description="space", layout=lay)
    handle = w.IntSlider(value=ex.handle, min=0, max=ex.basis.n_controls - 1, description="control",
                         continuous_update=False, layout=lay)
    axes = ("x (R)", "y (A)", "z (S)") if ex.units == "mm" else ("i", "j", "k")
    step = ex.max_offset / 100.0
    # the sliders start at the chosen control's current offset (a script may have moved it already), so
    # dragging one axis keeps the other two where they are
    start = [float(max(min(v, ex.max_offset), -ex.max_offset)) for v in ex.offset()]
    xyz = [w.FloatSlider(value=v, min=-ex.max_offset, max=ex.max_offset, step=step, description=f"{a} {ex.units}",
                         continuous_update=True, readout_format=".2f", layout=lay) for a, v in zip(axes, start)]
    color = w.ToggleButtons(options=list(ex.color_modes), value=ex.color_mode, description="colour")
    reset = w.Button(description="reset", icon="undo", button_style="warning")
    status = w.HTML(value=f"<code>{ex.status()}</code>")
    syncing = {"on": False}

    def sync(_ex):
        syncing["on"] = True
        try:
            space.value = ex.space_name
            handle.max = ex.basis.n_controls - 1
            handle.value = ex.handle
            for s, v in zip(xyz, ex.offset()):
                s.value = float(max(min(v, s.max), s.min))
            color.value = ex.color_mode
            status.value = f"<code>{ex.status()}</code>"
        finally:
            syncing["on"] = False

    def guarded(fn):
        def cb(change):
            if not syncing["on"]:
                fn(change)
        return cb

    space.observe(guarded(lambda ch: ex.set_space(ch["new"])), names="value")
    handle.observe(guarded(lambda ch: ex.select(ch["new"])), names="value")
    for s in xyz:
        s.observe(guarded(lambda ch: ex.move(*(t.value for t in xyz))), names="value")
    color.observe(guarded(lambda ch: ex.set_color(ch["new"])), names="value")
    reset.on_click(lambda _b: ex.reset())
    ex.on_change(sync)

    hint = w.HTML("<small>right-click (or press P over) the surface to pick the nearest control</small>")
    controls = w.VBox([space, handle, *xyz, color, reset, hint])
    return w.VBox([w.HBox([controls, view]), status])
