// Timing of history calls from Kotlin through the bindings (not a test): run by hand, see
// docs/mobile.md. Args: DATA_DIR TRIP_ID_OF_THE_LONG_TRIP [LIVE_TRIPS, default 5].
package org.plasys.mobile.bench

import org.plasys.mobile.ffi.ExportOptions
import org.plasys.mobile.Counting
import kotlinx.coroutines.flow.collect
import kotlinx.coroutines.launch
import kotlinx.coroutines.runBlocking
import org.plasys.mobile.LiveEvent
import org.plasys.mobile.PlasysClient
import org.plasys.mobile.ffi.TripSummary
import org.plasys.mobile.simulated

fun timeMs(
    runs: Int,
    block: () -> Unit,
): List<Double> {
    repeat(3) { block() } // warm-up (JIT, SQLite cache)
    return (1..runs).map {
        val t0 = System.nanoTime()
        block()
        (System.nanoTime() - t0) / 1e6
    }.sorted()
}

fun main(args: Array<String>) {
    val client = PlasysClient.openBlocking(args[0])
    val p = client.ffi
    val longTrip = args[1].toLong()
    var listed = 0
    val list = timeMs(20) { listed = p.listTrips(0UL, 10_000u).size }
    var points = 0
    val track = timeMs(20) { points = p.track(longTrip, ExportOptions()).points.size }
    println("measured: listTrips(0, 10000) -> $listed trips: median ${"%.1f".format(list[10])} ms, max ${"%.1f".format(list.last())} ms")
    println("measured: track($longTrip) -> $points points: median ${"%.1f".format(track[10])} ms, max ${"%.1f".format(track.last())} ms")
    // The Rust-side measurement's load (examples/live_latency.rs defaults): a 30 m walk at
    // real pace, 100 Hz, 4 samples per frame, 20-byte notifications. Each trip gives about 240
    // positions, so its p99 is its 2-3 slowest deliveries: several trips are timed and each is
    // printed. First the app's path (PlasysClient.liveTrip, a Flow), then a listener that
    // implements the generated interface directly (no thread kept attached).
    val trips = if (args.size > 2) args[2].toInt() else 5
    val flowP99 = ArrayList<ULong>()
    val rawP99 = ArrayList<ULong>()
    repeat(trips) {
        // Alternated, so that both paths see the same machine.
        val f = liveThroughFlow(client)
        flowP99.add(f.listenerLatencyP99Us)
        println("measured: flow ${f.positionsDelivered} positions, notification -> listener p50 ${f.listenerLatencyP50Us} us, p99 ${f.listenerLatencyP99Us} us")
        val listener = Counting()
        val trip = p.startLiveTrip(simulated(30.0, 1.0), listener)
        trip.waitWalkFinished(120.0)
        val r = trip.stop()
        trip.close()
        rawP99.add(r.listenerLatencyP99Us)
        println("measured: raw listener ${r.positionsDelivered} positions, p50 ${r.listenerLatencyP50Us} us, p99 ${r.listenerLatencyP99Us} us")
    }
    println("measured: p99 over $trips trips, median: flow ${flowP99.sorted()[trips / 2]} us, raw listener ${rawP99.sorted()[trips / 2]} us")
    client.close()
}

/** One simulated 30 m trip through the app's Flow; its summary. */
fun liveThroughFlow(client: PlasysClient): TripSummary =
    runBlocking {
        var summary: TripSummary? = null
        client.liveTrip(simulated(30.0, 1.0)).collect { ev ->
            when (ev) {
                is LiveEvent.Started ->
                    launch {
                        ev.control.awaitWalkFinished(120.0)
                        ev.control.stop()
                    }
                is LiveEvent.Stopped -> summary = ev.summary
                else -> {}
            }
        }
        summary ?: error("the live trip ended without a summary")
    }
