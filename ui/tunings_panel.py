"""The Tune page's saved-tunings panel: save (asking before an overwrite), load, delete with undo, compare.

Saved tunings are shared by everyone who uses the server (see docs/OPERATIONS.md, "Saved tunings are shared"); the
panel says so. Every name is shown as text (``ui.text.plain``).
"""

from __future__ import annotations

import streamlit as st

from ui import components, services, state, text, tunings
from willans_core import ParameterError, PowertrainParams, limits

#: Session keys of the panel: a save waiting for "overwrite or keep both", the last delete (for undo),
#: and a message to show once.
PENDING = "wl_tuning_pending"
UNDO = "wl_tuning_undo"
FLASH = "wl_tuning_flash"

SHARED_NOTE = (
    "Saved tunings are shared: everyone who uses this server sees them and can load or delete them "
    "(a delete can be undone). Do not put anything private in a name."
)


def _flash(kind: str, message: str) -> None:
    state.set_widget(FLASH, (kind, message))


def _save(store: tunings.TuningStore, vehicle_id: str, name: str, params: PowertrainParams, overwrite: bool) -> None:
    state.pop_value(PENDING)
    try:
        stored = store.save(vehicle_id, name, params, overwrite=overwrite, creator=state.creator_id())
    except tunings.NameTakenError:
        state.set_widget(PENDING, (vehicle_id, tunings.check_name(name), params.as_dict()))
        return
    except (ParameterError, tunings.StoreError) as exc:
        _flash("error", str(exc))
        return
    _flash("success", f"Saved '{stored}'." if not overwrite else f"Saved '{stored}' (replacing the earlier one).")


def _on_save(store, vehicle_id: str) -> None:
    """Save the parameters current when Save is pressed (the Tune panel may have moved them since this drew)."""
    _save(store, vehicle_id, state.widget("w_tuning_name", ""), state.current_params(), overwrite=False)


def _resolve(store, choice: str) -> None:
    pending = state.pop_value(PENDING)
    if pending is None or choice == "cancel":
        return
    vehicle_id, name, values = pending
    params = PowertrainParams(**values)
    if choice == "overwrite":
        _save(store, vehicle_id, name, params, overwrite=True)
    else:  # keep both: the new one under the first free "name (k)"
        try:
            new_name = store.free_name(vehicle_id, name)
        except (ParameterError, tunings.StoreError) as exc:
            _flash("error", str(exc))
            return
        _save(store, vehicle_id, new_name, params, overwrite=False)


def _delete(store, tuning: tunings.Tuning) -> None:
    try:
        store.delete(tuning.id)
    except tunings.StoreError as exc:
        _flash("error", str(exc))
        return
    state.set_widget(UNDO, (tuning.id, tuning.name))


def _restore(store, tuning_id: int, name: str) -> None:
    """Restore a recently deleted tuning (the list survives a reload: it is read from the store)."""
    state.set_widget(UNDO, (tuning_id, name))
    _undo(store)


def _undo(store) -> None:
    undo = state.pop_value(UNDO)
    if undo is None:
        return
    try:
        restored = store.undo_delete(undo[0])
    except tunings.StoreError as exc:
        _flash("error", str(exc))
        return
    if restored is None:
        _flash("warning", f"'{undo[1]}' could not be restored (it is gone from the store).")
    elif restored != undo[1]:
        _flash("success", f"Restored '{undo[1]}' as '{restored}' (its name was taken meanwhile).")
    else:
        _flash("success", f"Restored '{restored}'.")


def _summary(p: PowertrainParams) -> str:
    return (
        f"ME {100 * p.marginal_efficiency:.2f} %, offset {p.offset_w:.0f} W, "
        f"accessory {p.accessory_w:.0f} W, RF {100 * p.regen_fraction:.1f} %"
    )


def show(vehicle) -> None:
    """The panel's content (inside the page's expander)."""
    store = tunings.TuningStore()
    st.caption(SHARED_NOTE)
    if store.notice:
        st.warning(text.plain(store.notice))
    st.text_input("name for the current parameters", key="w_tuning_name", max_chars=tunings.MAX_NAME_LENGTH)
    st.button(
        "Save",
        key="w_tuning_save",
        on_click=_on_save,
        args=(store, vehicle.vehicle_id),
        disabled=not store.writable,
        icon=":material/save:",
    )
    pending = state.widget(PENDING)
    if pending is not None and pending[0] == vehicle.vehicle_id:
        st.warning(f"A tuning named '{text.plain(pending[1])}' exists for this vehicle. Replace it, or keep both?")
        row = st.container(horizontal=True, gap="small")
        row.button("Replace it", key="w_tuning_overwrite", on_click=_resolve, args=(store, "overwrite"))
        row.button("Keep both", key="w_tuning_keep_both", on_click=_resolve, args=(store, "keep"))
        row.button("Cancel", key="w_tuning_cancel", on_click=_resolve, args=(store, "cancel"))
    flash = state.pop_value(FLASH)
    if flash is not None:
        getattr(st, flash[0])(text.plain(flash[1]))
    undo = state.widget(UNDO)
    if undo is not None:
        row = st.container(horizontal=True, gap="small", vertical_alignment="center")
        row.caption(f"Deleted '{text.plain(undo[1])}'.")
        row.button("Undo delete", key="w_tuning_undo", on_click=_undo, args=(store,), icon=":material/undo:")

    try:
        saved = store.list(vehicle.vehicle_id, limit=limits.MAX_TUNINGS_LISTED)
        total = store.count(vehicle.vehicle_id) if len(saved) >= limits.MAX_TUNINGS_LISTED else len(saved)
        deleted = store.deleted(vehicle.vehicle_id)
    except tunings.StoreError as exc:
        st.error(text.plain(exc))
        saved, total, deleted = [], 0, []
    if total > len(saved):
        st.caption(f"The newest {len(saved)} of this vehicle's {total:d} saved tunings are listed.")
    for t in saved:
        st.markdown(f"**{text.plain(t.name)}**: {_summary(t.params)}")
        row = st.container(horizontal=True, gap="small")
        row.button("Load", key=f"w_tload_{t.id}", on_click=state.set_params, args=(t.params,), icon=":material/upload:")
        row.button(
            "Delete",
            key=f"w_tdel_{t.id}",
            on_click=_delete,
            args=(store, t),
            disabled=not store.writable,
            icon=":material/delete:",
        )
    if deleted:
        st.caption(f"Deleted in the last {tunings.UNDO_DAYS:d} days (anyone may restore them, as anyone may delete):")
        for tuning_id, name, _when in deleted:
            row = st.container(horizontal=True, gap="small", vertical_alignment="center")
            row.caption(text.plain(name))
            row.button(
                "Restore",
                key=f"w_trestore_{tuning_id}",
                on_click=_restore,
                args=(store, tuning_id, name),
                disabled=not store.writable,
                icon=":material/restore_from_trash:",
            )
    if len(saved) >= 2:
        import pandas as pd  # only for the comparison table

        rows = []
        for t in saved[: limits.MAX_TUNINGS_COMPARED]:
            res = services.residuals_pct(vehicle, t.params)
            lines = services.net_lines(vehicle, t.params)[1]
            rows.append(
                {
                    "name": t.name,
                    "ME [%]": 100 * t.params.marginal_efficiency,
                    "offset [W]": t.params.offset_w,
                    "accessory [W]": t.params.accessory_w,
                    "RF [%]": 100 * t.params.regen_fraction,
                    "City residual [%]": res["udds"],
                    "Highway residual [%]": res["hwfet"],
                    "model ME_net [%]": 100 * lines.marginal_efficiency_net,
                }
            )
        shown = min(len(saved), limits.MAX_TUNINGS_COMPARED)
        st.markdown("Compare saved tunings" + (f" (the newest {shown:d})" if len(saved) > shown else ""))
        components.table(pd.DataFrame(rows), "saved_tunings", key="saved_tunings")
