package org.plasys.demo.library

import kotlinx.coroutines.runBlocking
import kotlin.math.hypot
import org.junit.After
import org.junit.Assert.assertEquals
import org.junit.Assert.assertNull
import org.junit.Assert.assertTrue
import org.junit.Assert.fail
import org.junit.Rule
import org.junit.Test
import org.junit.rules.Timeout
import org.plasys.demo.state.AppError
import org.plasys.demo.state.ErrorAction
import org.plasys.demo.state.InMemorySettings
import org.plasys.demo.state.LinkPhase
import org.plasys.demo.state.LivePresenter
import org.plasys.demo.state.LiveState
import org.plasys.demo.state.PhoneFix
import org.plasys.demo.state.TripState

/** The live screen's state on the real library, simulated module. */
class LivePresenterTest {
    private val lib = LibraryFixture()

    /** A hang (a trip that never stops) fails the test instead of the whole CI run. */
    @get:Rule
    val timeout: Timeout = Timeout.seconds(120)

    @After
    fun tearDown() = lib.close()

    private fun presenter(source: org.plasys.demo.state.TripSource.Simulated) =
        LivePresenter(lib.gateway, InMemorySettings(demoMode = true), lib.clock, lib.scope, source)

    @Test
    fun aDemoTripGoesIdleStartingRecordingStoppingFinishedAndStoresTheDistanceShown() {
        val live = presenter(LibraryFixture.quickWalk(distanceM = 25.0))
        val seen = lib.record(live.state)
        assertTrue(live.state.value is LiveState.Idle)
        live.start()
        val walking = lib.await(live.state, what = "10 m walked") {
            it is LiveState.Recording && it.trip.distanceM > 10.0
        } as LiveState.Recording
        assertTrue("the link is streaming while positions arrive: ${walking.trip.link}", walking.trip.link.phase is LinkPhase.Streaming)
        assertTrue("steps are counted", walking.trip.steps > 0)
        assertTrue("the path is drawn", walking.trip.path.size >= 2)
        assertTrue("the path carries its uncertainty", walking.trip.path.all { it.sigmaM >= 0.0 })
        // The simulated walk brings its own GPS: the phone's (wherever it really is) is not mixed in.
        live.onPhoneLocation(PhoneFix(lib.clock.elapsedRealtimeNanos(), 41.1780, -8.6080, 120.0, 4.0))
        assertEquals(0, (live.state.value as LiveState.Recording).trip.gps.phoneFixes)
        lib.await(live.state, what = "most of the walk") { it is LiveState.Recording && it.trip.distanceM > 18.0 } // the live distance lags a stride or two
        Thread.sleep(1500) // the last stride of the walk
        runBlocking { live.stop()?.join() ?: fail("stop() did nothing while recording") }
        val done = live.state.value as? LiveState.Finished ?: throw AssertionError("not finished: ${live.state.value}")

        // What the user saw last is what was stored, and it is about the walk's length.
        assertEquals(done.last.distanceM, done.summary.distanceM, 1e-9)
        assertEquals(25.0, done.summary.distanceM, 25.0 * 0.1)
        assertEquals(walking.trip.tripId, done.summary.tripId)
        assertTrue(done.summary.steps >= walking.trip.steps)

        val order = listOf(LiveState.Idle::class, LiveState.Starting::class, LiveState.Recording::class, LiveState.Stopping::class, LiveState.Finished::class)
        val phases = seen.map { s -> order.indexOf(s::class) }.fold(mutableListOf<Int>()) { acc, i -> if (acc.lastOrNull() != i) acc += i; acc }
        assertEquals("phases in order, each once: $phases", (0..4).toList(), phases)
        // Durations only grow, distances only grow, while recording.
        val rec = seen.filterIsInstance<LiveState.Recording>().map { it.trip }
        assertTrue(rec.zipWithNext().all { (a, b) -> b.durationS >= a.durationS && b.distanceM >= a.distanceM - 1e-9 })
        live.dismiss()
        assertTrue(live.state.value is LiveState.Idle)
    }

    @Test
    fun aDisconnectShowsReconnectingThenStreamingAgainAndIsCounted() {
        val live = presenter(LibraryFixture.quickWalk(distanceM = 25.0, disconnectAtS = listOf(6.0), disconnectForS = listOf(2.0)))
        val seen = lib.record(live.state)
        live.start()
        lib.await(live.state, what = "the link to drop") {
            it is LiveState.Recording && it.trip.link.phase is LinkPhase.Reconnecting
        }
        val back = lib.await(live.state, what = "the link to come back") {
            it is LiveState.Recording && it.trip.link.phase is LinkPhase.Streaming && it.trip.link.drops >= 1
        } as LiveState.Recording
        assertTrue("time without data is shown: ${back.trip.link}", back.trip.link.gapS > 0.5)
        val labels = seen.filterIsInstance<LiveState.Recording>().map { it.trip.link.label }.distinct()
        assertTrue("the phase is written out: $labels", labels.any { it.startsWith("Reconnecting (attempt") })
        assertTrue(labels.contains("Streaming"))
        runBlocking { live.stop()?.join() }
        val done = live.state.value as LiveState.Finished
        assertTrue("the stored trip counts the disconnect: ${done.summary}", done.summary.disconnects >= 1)
    }

    // The test that hung in round one: the first trip was stopped within ~0.1 s of its start
    // (before the foot's still start), the library's stop failed, and the flow the presenter
    // collects never ended. Now it walks first; the failed stop has its own test below.
    @Test
    fun aSecondTripIsRefusedWhileOneRecords() {
        val live = presenter(LibraryFixture.quickWalk(distanceM = 40.0))
        live.start()
        lib.await(live.state, what = "5 m walked") { it is LiveState.Recording && it.trip.distanceM > 5.0 }
        assertNull("the presenter does not start twice", live.start())
        // Another screen (or app) asking the library directly is refused with the typed error.
        val second = presenter(LibraryFixture.quickWalk())
        second.start()
        val failed = lib.await(second.state, what = "the refusal") { it is LiveState.Failed } as LiveState.Failed
        assertTrue(failed.error.toString(), failed.error is AppError.AlreadyRecording)
        assertEquals(ErrorAction.SHOW_LIVE_TRIP, failed.error.action)
        assertTrue("a readable message: ${failed.error.message}", failed.error.message.contains("already being recorded"))
        assertTrue("the first trip records on: ${live.state.value}", live.state.value is LiveState.Recording)
        runBlocking { live.stop()?.join() }
        val done = live.state.value as? LiveState.Finished ?: throw AssertionError("not finished: ${live.state.value}")
        assertTrue("the first trip is stored with its distance: ${done.summary}", done.summary.distanceM > 5.0)
        second.dismiss()
        assertTrue(second.state.value is LiveState.Idle)
    }

    @Test
    fun stopRightAfterStartSaysWhyAndKeepsTheTrip() {
        // In real time, so that the stop surely comes before the 0.5 s the foot must rest.
        val live = presenter(LibraryFixture.quickWalk(distanceM = 30.0).copy(pace = 1.0))
        live.start()
        val rec = lib.await(live.state, what = "recording") { it is LiveState.Recording } as LiveState.Recording
        runBlocking { live.stop()?.join() ?: fail("stop() did nothing while recording") }
        val failed = live.state.value as? LiveState.Failed ?: throw AssertionError("not failed: ${live.state.value}")
        assertTrue(failed.error.toString(), failed.error is AppError.Unprocessable)
        assertTrue("the library's reason: ${failed.error.message}", failed.error.message.contains("still"))
        assertEquals(ErrorAction.SHOW_HISTORY, failed.error.action)
        // Nothing is lost: the trip is listed, marked interrupted; and a new trip can start.
        val rows = runBlocking { lib.gateway.listTrips(10, 0) }
        assertEquals(listOf(rec.trip.tripId), rows.map { it.id })
        assertEquals(TripState.INTERRUPTED, rows.single().state)
        live.dismiss()
        assertTrue(live.state.value is LiveState.Idle)
        val again = presenter(LibraryFixture.quickWalk(distanceM = 10.0))
        again.start()
        lib.await(again.state, what = "the next trip recording") { it is LiveState.Recording && it.trip.distanceM > 5.0 }
        runBlocking { again.stop()?.join() }
        assertTrue("${again.state.value}", again.state.value is LiveState.Finished)
    }

    @Test
    fun phoneFixesReachTheTripWithTheirAge() {
        // A simulated module without GPS of its own, as a real module is: the phone's GPS is fed in.
        val live = presenter(LibraryFixture.quickWalk(distanceM = 20.0).copy(feedGps = false))
        live.start()
        lib.await(live.state, what = "recording") { it is LiveState.Recording && it.trip.distanceM > 2.0 }
        val now = lib.clock.elapsedRealtimeNanos()
        repeat(3) { i ->
            live.onPhoneLocation(PhoneFix(now - (3 - i) * 1_000_000_000L, 41.1780 + i * 1e-5, -8.6080, 120.0, 4.0))
        }
        val s = live.state.value as LiveState.Recording
        assertEquals(3, s.trip.gps.phoneFixes)
        runBlocking { live.stop()?.join() }
        val done = live.state.value as LiveState.Finished
        val detail = runBlocking { lib.gateway.trip(done.summary.tripId) }
        assertTrue("the phone's fixes are stored with the trip (and the simulated module's): ${detail.gpsFixes}", detail.gpsFixes >= 3)
    }

    @Test
    fun whenTheFusionAnchorsOnGpsThePathIsRedrawnWhereTheFusionPlacesIt() {
        // The simulated walk brings its GPS: the fusion anchors the trip and revises the positions it gave.
        val live = presenter(LibraryFixture.quickWalk(distanceM = 40.0))
        val seen = lib.record(live.state)
        live.start()
        lib.await(live.state, what = "a revised track and 30 m walked") {
            it is LiveState.Recording && it.trip.trackRevision >= 1 && it.trip.distanceM > 30.0
        }
        runBlocking { live.stop()?.join() ?: fail("stop() did nothing while recording") }
        val views = seen.filterIsInstance<LiveState.Recording>().map { it.trip }
        val i = views.indexOfFirst { it.trackRevision >= 1 }
        val (before, after) = views[i - 1] to views[i]
        // The anchoring moved the drawn path (the foot's own frame is not east-north) ...
        val moved = before.path.zip(after.path).maxOf { (a, b) -> hypot(a.eastM - b.eastM, a.northM - b.northM) }
        assertTrue("the path before the revision was redrawn (moved $moved m)", moved > 0.5)
        // ... and the live positions that follow continue it without a jump (a stride or so apart).
        val last = views.last().path
        val jump = last.zipWithNext().maxOf { (a, b) -> hypot(b.eastM - a.eastM, b.northM - a.northM) }
        assertTrue("no jump in the drawn path after the revision: $jump m", jump < 2.5)
    }
}
