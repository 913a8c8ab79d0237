package org.plasys.demo.ui

import android.app.AlertDialog
import android.content.Intent
import android.os.Bundle
import kotlinx.coroutines.CoroutineScope
import org.plasys.demo.state.ExportFormat
import org.plasys.demo.state.Format
import org.plasys.demo.state.HistoryPresenter
import org.plasys.demo.state.TripDetailState

/**
 * One trip: numbers, link summary, the path with its uncertainty; export GPX / GeoJSON and
 * share it, delete with confirmation, reprocess with another method.
 */
class TripDetailActivity : ScreenActivity() {
    private val body by lazy { column().apply { setPadding(0, 0, 0, 0) } }
    private val path by lazy { PathView(this) }
    private var tripId = -1L
    private var confirmShown = false

    override fun onCreate(savedInstanceState: Bundle?) {
        super.onCreate(savedInstanceState)
        tripId = intent.getLongExtra(EXTRA_TRIP, -1)
        title = "Trip $tripId"
        root.addAll(label("Trip $tripId", TextSize.TITLE, bold = true), body)
        app.history.open(tripId)
    }

    override fun observe(scope: CoroutineScope) {
        scope.render(app.history.detail) { show(it) }
    }

    private fun show(s: TripDetailState) {
        body.removeAllViews()
        when (s) {
            TripDetailState.Closed -> finish()
            is TripDetailState.Loading -> body.addAll(label("Loading…"))
            is TripDetailState.Deleted -> finish()
            is TripDetailState.Failed -> body.addAll(errorBox(s.error) { app.history.open(tripId) })
            is TripDetailState.Shown -> {
                val d = s.detail
                val r = d.row
                body.addAll(
                    label(Format.date(r.startedAtUnixS) + " · " + HistoryPresenter.stateLabel(r.state)),
                    label(r.distanceM?.let { Format.metres(it) } ?: "distance unknown", TextSize.BIG_NUMBER, bold = true),
                    label(
                        listOfNotNull(
                            r.steps?.let { "$it steps" },
                            d.strides?.let { "$it strides" },
                            r.durationS?.let { Format.duration(it) },
                            "method ${r.method}",
                        ).joinToString(" · "),
                    ),
                    label(
                        "Link: ${d.disconnects} disconnects, ${d.lostSamples} samples lost, ${d.corruptFrames} corrupt frames" +
                            (d.gapS?.let { ", ${Format.duration(it)} not navigated" } ?: "") + " · ${d.gpsFixes} GPS fixes",
                        TextSize.SMALL,
                    ),
                    path,
                )
                path.show(d.track, isFinished = true)
                s.work?.let { body.addAll(label(it.label)) }
                s.error?.let { e -> body.addAll(errorBox(e) { app.history.dismissError() }) }
                val idle = s.work == null
                body.addAll(
                    button("Export GPX", "Export trip $tripId as GPX and share it") { app.history.export(ExportFormat.GPX) }
                        .apply { isEnabled = idle },
                    button("Export GeoJSON", "Export trip $tripId as GeoJSON and share it") {
                        app.history.export(ExportFormat.GEOJSON)
                    }.apply { isEnabled = idle },
                    button("Reprocess…", "Navigate trip $tripId again with another method") { chooseMethod(d.methods) }
                        .apply { isEnabled = idle && d.methods.isNotEmpty() },
                    button("Delete…", "Delete trip $tripId") { app.history.askDelete() }.apply { isEnabled = idle },
                )
                s.share?.let { file ->
                    app.history.shareHandled()
                    share(file)
                }
                if (s.confirmingDelete && !confirmShown) {
                    confirmShown = true
                    confirm(
                        "Delete trip $tripId?",
                        "Its recording, track and GPS fixes are removed from this phone. This cannot be undone.",
                        "Delete",
                        onYes = { confirmShown = false; app.history.confirmDelete() },
                        onNo = { confirmShown = false; app.history.cancelDelete() },
                    )
                }
            }
        }
    }

    private fun chooseMethod(methods: List<String>) {
        AlertDialog.Builder(this)
            .setTitle("Reprocess with")
            .setItems(methods.toTypedArray()) { _, i -> app.history.reprocess(methods[i]) }
            .setNegativeButton("Cancel", null)
            .show()
    }

    private fun share(file: org.plasys.demo.state.ExportedTrip) {
        val uri = ExportProvider.write(this, file)
        val send = Intent(Intent.ACTION_SEND)
            .setType(file.mimeType)
            .putExtra(Intent.EXTRA_STREAM, uri)
            .putExtra(Intent.EXTRA_SUBJECT, file.fileName)
            .addFlags(Intent.FLAG_GRANT_READ_URI_PERMISSION)
        startActivity(Intent.createChooser(send, "Share ${file.fileName}"))
    }

    override fun onDestroy() {
        if (isFinishing) app.history.close()
        super.onDestroy()
    }

    companion object {
        /** The trip id (Long) to show. */
        const val EXTRA_TRIP = "trip_id"
    }
}
