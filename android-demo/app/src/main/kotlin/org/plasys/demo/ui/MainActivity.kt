package org.plasys.demo.ui

import android.content.Intent
import android.os.Bundle
import kotlinx.coroutines.CoroutineScope
import org.plasys.demo.state.LiveState
import org.plasys.demo.state.PairState

/** The home screen: where the app stands (module or demo mode, a trip recording) and the four screens. */
class MainActivity : ScreenActivity() {
    private val status by lazy { label() }
    private val liveStatus by lazy { label() }

    override fun onCreate(savedInstanceState: Bundle?) {
        super.onCreate(savedInstanceState)
        title = "PLASYS"
        root.addAll(
            label("PLASYS", TextSize.TITLE, bold = true),
            label("Steps, distance and path from your shoe module, with no network.", TextSize.SMALL),
            status,
            liveStatus,
            button("Live trip", "Open the live trip screen") { open(LiveActivity::class.java) },
            button("History", "Open the trip history") { open(HistoryActivity::class.java) },
            button("Calibrate", "Open calibration walks and your profile") { open(CalibrateActivity::class.java) },
            button("Shoe module", "Pair, forget, or use demo mode") { open(PairActivity::class.java) },
        )
        app.bluetoothInitError?.let { root.addAll(label("Bluetooth unavailable: $it. Demo mode works.", TextSize.SMALL)) }
    }

    override fun onResume() {
        super.onResume()
        app.pair.load()
    }

    override fun observe(scope: CoroutineScope) {
        scope.render(app.pair.state) { s: PairState ->
            val paired = s.paired
            status.text = when {
                s.demoMode -> "Mode: demo (simulated shoe module)"
                paired != null -> "Module: ${paired.name ?: "PLASYS module"} (${paired.id})"
                else -> "No module paired: open Shoe module to pair one, or use demo mode"
            }
        }
        scope.render(app.live.state) { s ->
            liveStatus.text = when (s) {
                is LiveState.Recording -> "Recording a trip now (trip ${s.trip.tripId})"
                is LiveState.Starting -> "Starting a trip…"
                is LiveState.Stopping -> "Saving the trip…"
                else -> ""
            }
        }
    }

    private fun open(c: Class<*>) = startActivity(Intent(this, c))
}
