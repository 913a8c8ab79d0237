package org.plasys.demo.library

import kotlinx.coroutines.CoroutineScope
import kotlinx.coroutines.Dispatchers
import kotlinx.coroutines.SupervisorJob
import kotlinx.coroutines.cancel
import kotlinx.coroutines.flow.StateFlow
import kotlinx.coroutines.flow.first
import kotlinx.coroutines.launch
import kotlinx.coroutines.runBlocking
import kotlinx.coroutines.withTimeout
import org.plasys.demo.state.MonotonicClock
import org.plasys.demo.state.TripSource
import java.io.File
import java.nio.file.Files
import java.util.Collections

/**
 * The real library (the host build, loaded through JNA) on a fresh data directory, and a scope
 * for the presenters. Closed after each test.
 */
class LibraryFixture : AutoCloseable {
    val dir: File = Files.createTempDirectory("plasys-app-test").toFile()
    val gateway: LibraryGateway = LibraryGateway.open(dir.absolutePath)
    val scope = CoroutineScope(SupervisorJob() + Dispatchers.Default)

    /** A clock that reads the JVM's monotonic time (what SystemClock.elapsedRealtimeNanos is to a phone). */
    val clock = MonotonicClock { System.nanoTime() }

    /** Every value [flow] takes from now on (as seen by an unconfined collector). */
    fun <T> record(flow: StateFlow<T>): MutableList<T> {
        val seen = Collections.synchronizedList(mutableListOf<T>())
        scope.launch(Dispatchers.Unconfined) { flow.collect { seen += it } }
        return seen
    }

    /** Waits (at most [timeoutS]) until [flow]'s value satisfies [predicate]. */
    fun <T> await(flow: StateFlow<T>, timeoutS: Double = 60.0, what: String, predicate: (T) -> Boolean): T =
        runBlocking {
            try {
                withTimeout((timeoutS * 1000).toLong()) { flow.first(predicate) }
            } catch (e: kotlinx.coroutines.TimeoutCancellationException) {
                throw AssertionError("timed out after $timeoutS s waiting for $what; last state: ${flow.value}")
            }
        }

    override fun close() {
        scope.cancel()
        gateway.close()
        dir.deleteRecursively()
    }

    companion object {
        /**
         * A short simulated walk delivered 8x faster than real time, with no link faults unless
         * asked: a test trip takes a few seconds.
         */
        fun quickWalk(
            distanceM: Double = 25.0,
            disconnectAtS: List<Double> = emptyList(),
            disconnectForS: List<Double> = emptyList(),
        ) = TripSource.Simulated(
            distanceM = distanceM,
            seed = 3,
            pace = 8.0,
            lossPct = 0.0,
            disconnectAtS = disconnectAtS,
            disconnectForS = disconnectForS,
        )
    }
}
