// Timing of history calls from Kotlin through the bindings (not a test): run by hand, see
// docs/mobile.md. Args: DATA_DIR TRIP_ID_OF_THE_LONG_TRIP.
package org.plasys.mobile.bench

import org.plasys.mobile.ffi.ExportOptions
import org.plasys.mobile.Counting
import org.plasys.mobile.ffi.Plasys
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
    val p = Plasys.open(args[0])
    val longTrip = args[1].toLong()
    var listed = 0
    val list = timeMs(20) { listed = p.listTrips(0UL, 10_000u).size }
    var points = 0
    val track = timeMs(20) { points = p.track(longTrip, ExportOptions()).points.size }
    println("measured: listTrips(0, 10000) -> $listed trips: median ${"%.1f".format(list[10])} ms, max ${"%.1f".format(list.last())} ms")
    println("measured: track($longTrip) -> $points points: median ${"%.1f".format(track[10])} ms, max ${"%.1f".format(track.last())} ms")
    // The Rust-side measurement's load (examples/live_latency.rs defaults): a 30 m walk at
    // real pace, 100 Hz, 4 samples per frame, 20-byte notifications.
    val listener = Counting()
    val trip = p.startLiveTrip(simulated(30.0, 1.0), listener)
    trip.waitWalkFinished(120.0)
    val s = trip.stop()
    trip.close()
    println(
        "measured: live 30 m at pace 1: ${s.positionsDelivered} positions to the Kotlin listener, " +
            "notification -> listener p50 ${s.listenerLatencyP50Us} us, p99 ${s.listenerLatencyP99Us} us",
    )
    p.shutdown()
    p.close()
}
