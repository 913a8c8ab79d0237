package org.plasys.demo.ui

import android.content.Intent
import android.os.Bundle
import kotlinx.coroutines.CoroutineScope
import org.plasys.demo.state.Format
import org.plasys.demo.state.HistoryListState
import org.plasys.demo.state.HistoryPresenter
import org.plasys.demo.state.TripRow
import org.plasys.demo.state.TripState

/** Trip history: newest first (date, distance, duration, state; interrupted trips marked), paged. */
class HistoryActivity : ScreenActivity() {
    private val list by lazy { column().apply { setPadding(0, 0, 0, 0) } }

    override fun onCreate(savedInstanceState: Bundle?) {
        super.onCreate(savedInstanceState)
        title = "History"
        root.addAll(label("History", TextSize.TITLE, bold = true), list)
    }

    override fun onResume() {
        super.onResume()
        app.history.refresh()
    }

    override fun observe(scope: CoroutineScope) {
        scope.render(app.history.list) { show(it) }
    }

    private fun show(s: HistoryListState) {
        list.removeAllViews()
        s.error?.let { e -> list.addAll(errorBox(e) { app.history.refresh() }) }
        if (s.rows.isEmpty() && !s.loading && s.error == null) {
            list.addAll(label("No trips yet. Record one on the Live trip screen (demo mode works without a module)."))
        }
        for (row in s.rows) list.addAll(rowButton(row))
        if (s.loading) list.addAll(label("Loading…"))
        if (s.canLoadMore && !s.loading) list.addAll(button("Load more", "Load older trips") { app.history.loadMore() })
    }

    private fun rowButton(row: TripRow): android.view.View {
        val text = buildString {
            append(Format.date(row.startedAtUnixS))
            append(" · ")
            append(row.distanceM?.let { Format.metres(it) } ?: "distance unknown")
            row.durationS?.let { append(" · ").append(Format.duration(it)) }
            if (row.state != TripState.FINISHED) append(" · ").append(HistoryPresenter.stateLabel(row.state).uppercase())
        }
        return button(text, "Trip ${row.id}: $text. Open details") {
            startActivity(Intent(this, TripDetailActivity::class.java).putExtra(TripDetailActivity.EXTRA_TRIP, row.id))
        }
    }
}
