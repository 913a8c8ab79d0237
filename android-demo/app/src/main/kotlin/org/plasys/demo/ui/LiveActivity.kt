package org.plasys.demo.ui

import android.content.Intent
import android.os.Bundle
import android.view.WindowManager
import kotlinx.coroutines.CoroutineScope
import org.plasys.demo.service.RecordingService
import org.plasys.demo.state.AppError
import org.plasys.demo.state.ErrorAction
import org.plasys.demo.state.Format
import org.plasys.demo.state.LiveState
import org.plasys.demo.state.LiveTripView

/**
 * The live trip: distance, steps, pace, duration, the path with its uncertainty, the link
 * state with its counters, GPS quality and whether navigation uses it. Start and Stop go
 * through [RecordingService], which keeps recording with the screen off.
 */
class LiveActivity : ScreenActivity() {
    private val heading by lazy { label("", TextSize.TITLE, bold = true) }
    private val distance by lazy { label("", TextSize.BIG_NUMBER, bold = true) }
    private val numbers by lazy { label() }
    private val link by lazy { label() }
    private val gps by lazy { label() }
    private val path by lazy { PathView(this) }
    private val actions by lazy { column().apply { setPadding(0, 0, 0, 0) } }

    override fun onCreate(savedInstanceState: Bundle?) {
        super.onCreate(savedInstanceState)
        title = "Live trip"
        root.addAll(heading, distance, numbers, link, gps, path, actions)
    }

    override fun observe(scope: CoroutineScope) {
        scope.render(app.live.state) { show(it) }
    }

    private fun show(s: LiveState) {
        actions.removeAllViews()
        // Keep the screen on while the user watches a trip; the service records either way.
        if (s is LiveState.Recording) window.addFlags(WindowManager.LayoutParams.FLAG_KEEP_SCREEN_ON)
        else window.clearFlags(WindowManager.LayoutParams.FLAG_KEEP_SCREEN_ON)
        when (s) {
            is LiveState.Idle -> {
                heading.text = if (s.demo) "Ready (demo: simulated module)" else "Ready"
                showTrip(null)
                actions.addAll(
                    button("Start trip", if (s.demo) "Start a trip on the simulated module" else "Start a trip on your shoe module") {
                        RecordingService.start(this)
                    },
                )
            }
            is LiveState.Starting -> {
                heading.text = "Connecting to the shoe module…"
                showTrip(null)
            }
            is LiveState.Recording -> {
                heading.text = "Recording trip ${s.trip.tripId}" + if (s.trip.demo) " (demo)" else ""
                showTrip(s.trip)
                actions.addAll(button("Stop", "Stop and save the trip") { RecordingService.stop(this) })
            }
            is LiveState.Stopping -> {
                heading.text = "Saving the trip…"
                showTrip(s.trip)
            }
            is LiveState.Finished -> {
                heading.text = "Trip ${s.summary.tripId} saved"
                showTrip(s.last, finished = true)
                distance.text = Format.metres(s.summary.distanceM)
                numbers.text = "${s.summary.steps} steps · ${Format.duration(s.summary.durationS)} · " +
                    "${s.summary.strides} strides\nLink: ${s.summary.disconnects} disconnects, " +
                    "${s.summary.lostSamples} samples lost, ${Format.duration(s.summary.gapS)} not navigated"
                actions.addAll(
                    button("Show in history", "Open trip ${s.summary.tripId} in the history") {
                        startActivity(Intent(this, TripDetailActivity::class.java).putExtra(TripDetailActivity.EXTRA_TRIP, s.summary.tripId))
                        app.live.dismiss()
                    },
                    button("New trip", "Back to the start screen") { app.live.dismiss() },
                )
            }
            is LiveState.Failed -> {
                heading.text = "The trip could not go on"
                showTrip(s.last)
                if (s.error is AppError.Unprocessable) {
                    actions.addAll(label("Nothing recorded is lost: the trip is in the history, marked interrupted, and can be reprocessed there."))
                }
                actions.addAll(
                    errorBox(s.error) {
                        app.live.dismiss()
                        when (s.error.action) {
                            ErrorAction.ENABLE_BLUETOOTH, ErrorAction.GRANT_PERMISSIONS, ErrorAction.PAIR,
                            ErrorAction.USE_DEMO_MODE,
                            -> startActivity(Intent(this, PairActivity::class.java))
                            ErrorAction.RETRY -> RecordingService.start(this)
                            ErrorAction.SHOW_HISTORY -> startActivity(Intent(this, HistoryActivity::class.java))
                            else -> Unit
                        }
                    },
                )
            }
        }
    }

    private fun showTrip(t: LiveTripView?, finished: Boolean = false) {
        if (t == null) {
            distance.text = Format.metres(0.0)
            numbers.text = ""
            link.text = ""
            gps.text = ""
            path.show(emptyList(), false)
            return
        }
        distance.text = Format.metres(t.distanceM)
        distance.contentDescription = "Distance ${Format.metres(t.distanceM)}"
        numbers.text = "${t.steps} steps · ${Format.duration(t.durationS)} · pace ${Format.pace(t.paceSPerKm)} · " +
            "±${Format.metres(t.sigmaM)}"
        val l = t.link
        link.text = "Link: ${l.label} · ${l.drops} drops, ${l.lostSamples} samples lost, " +
            "${l.corruptFrames} corrupt, ${Format.duration(l.gapS)} without data"
        gps.text = t.gps.label + " · ${t.gps.phoneFixes} phone fixes"
        path.show(t.path, finished)
    }
}
