// JVM tests of the Kotlin bindings against the host-built cdylib (loaded by JNA), through the
// idiomatic layer (PlasysClient) and the generated objects. Run by mobile-bindings/test-bindings.sh.
package org.plasys.mobile

import kotlinx.coroutines.flow.toList
import kotlinx.coroutines.launch
import kotlinx.coroutines.runBlocking
import org.junit.After
import org.junit.Assert.assertEquals
import org.junit.Assert.assertFalse
import org.junit.Assert.assertNotNull
import org.junit.Assert.assertTrue
import org.junit.Assert.fail
import org.junit.Before
import org.junit.Test
import org.junit.runner.JUnitCore
import org.junit.runner.notification.Failure
import org.junit.runner.notification.RunListener
import org.plasys.mobile.ffi.CalibrationListener
import org.plasys.mobile.ffi.CalibrationOutcome
import org.plasys.mobile.ffi.CalibrationProgress
import org.plasys.mobile.ffi.ExportFormat
import org.plasys.mobile.ffi.ExportOptions
import org.plasys.mobile.ffi.FusionState
import org.plasys.mobile.ffi.GpsFixRecord
import org.plasys.mobile.ffi.GpsStatus
import org.plasys.mobile.ffi.LinkPhase
import org.plasys.mobile.ffi.LinkStatusRecord
import org.plasys.mobile.ffi.LivePosition
import org.plasys.mobile.ffi.LiveStep
import org.plasys.mobile.ffi.LiveTripListener
import org.plasys.mobile.ffi.ModuleSource
import org.plasys.mobile.ffi.NavMethod
import org.plasys.mobile.ffi.Plasys
import org.plasys.mobile.ffi.PlasysException
import org.plasys.mobile.ffi.SimulatedFaults
import org.plasys.mobile.ffi.SimulatedWalk
import org.plasys.mobile.ffi.TripStatus
import java.io.File
import java.nio.file.Files
import java.util.concurrent.atomic.AtomicInteger
import javax.xml.parsers.DocumentBuilderFactory

fun simulated(
    distanceM: Double,
    pace: Double,
    seed: ULong = 1UL,
) = ModuleSource.Simulated(SimulatedWalk(distanceM, seed, pace, true, SimulatedFaults()))

class BindingsTest {
    private lateinit var dir: File

    @Before fun setUp() {
        dir = Files.createTempDirectory("plasys-kt").toFile()
    }

    @After fun tearDown() {
        dir.deleteRecursively()
    }

    // The phone's Doppler speed and course go in with its fix (named, optional arguments:
    // the five-argument call of an app written before them still compiles) and come back from
    // history; a NaN speed is refused with the field named.
    @Test fun thePhonesDopplerVelocityIsStoredWithItsFix() {
        Plasys.open(dir.path).use { p ->
            val walk = SimulatedWalk(10.0, 4UL, 50.0, false, SimulatedFaults())
            val trip = p.startLiveTrip(ModuleSource.Simulated(walk), Counting())
            trip.pushGps(GpsFixRecord(1.0, 41.178, -8.608, 120.0, 4.0, speedMps = 1.4, bearingDeg = 87.5, bearingAccDeg = 6.0))
            trip.pushGps(GpsFixRecord(2.0, 41.1781, -8.608, 120.0, 4.0))
            try {
                trip.pushGps(GpsFixRecord(3.0, 41.1782, -8.608, 120.0, 4.0, speedMps = Double.NaN))
                fail("a NaN speed was accepted")
            } catch (e: PlasysException.InvalidInput) {
                assertTrue(e.message!!, e.message!!.contains("speed_mps"))
            }
            assertTrue(trip.waitWalkFinished(60.0))
            val summary = trip.stop()
            trip.close()
            val fixes = p.gpsFixes(summary.tripId)
            assertEquals(2, fixes.size)
            assertEquals(1.4, fixes[0].speedMps!!, 0.0)
            assertEquals(87.5, fixes[0].bearingDeg!!, 0.0)
            assertEquals(null, fixes[0].speedAccMps)
            assertEquals(null, fixes[1].speedMps)
            p.shutdown()
        }
    }

    @Test fun simulatedTripEndToEndThroughTheFlow() =
        runBlocking {
            PlasysClient.open(dir.path).use { client ->
                val events =
                    client.liveTrip(simulated(12.0, 40.0)).let { flow ->
                        val collected = mutableListOf<LiveEvent>()
                        flow.collect { ev ->
                            collected += ev
                            if (ev is LiveEvent.Started) {
                                launch {
                                    assertTrue("walk delivered", ev.control.awaitWalkFinished(120.0))
                                    ev.control.stop()
                                }
                            }
                        }
                        collected
                    }
                assertTrue("first event is Started", events.first() is LiveEvent.Started)
                val stopped = events.last()
                assertTrue("last event is Stopped, got $stopped", stopped is LiveEvent.Stopped)
                val summary = (stopped as LiveEvent.Stopped).summary
                val links = events.filterIsInstance<LiveEvent.Link>().map { it.status.phase }
                assertEquals(LinkPhase.Connecting, links.first())
                assertTrue("then streaming: $links", links[1] is LinkPhase.Streaming)
                val positions = events.filterIsInstance<LiveEvent.Position>().map { it.position }
                assertTrue("positions seen: ${positions.size}", positions.size > 10)
                assertTrue("time goes forward", positions.zipWithNext().all { (a, b) -> a.tS <= b.tS })
                assertTrue("distance never shrinks", positions.zipWithNext().all { (a, b) -> a.distanceM <= b.distanceM })
                val steps = events.filterIsInstance<LiveEvent.Step>().map { it.step.steps.toInt() }
                assertTrue("steps counted: $steps", steps.size >= 8)
                assertTrue("steps only go up: $steps", steps.zipWithNext().all { (a, b) -> a < b })
                assertEquals("the stored steps are the last published", summary.nav.steps.toInt(), steps.last())
                // The stored distance is the last one the listener saw.
                assertEquals(summary.nav.distanceM, positions.last().distanceM, 0.0)
                assertTrue("12 m walk measured ${summary.nav.distanceM}", summary.nav.distanceM in 9.0..15.0)
                assertTrue(events.any { it is LiveEvent.Gps })

                // History: the trip is there, finished, with the same distance.
                val listed = client.listTrips(0, 10)
                assertEquals(1, listed.size)
                assertEquals(summary.tripId, listed[0].tripId)
                assertEquals(TripStatus.FINISHED, listed[0].status)
                assertEquals(summary.nav.distanceM, listed[0].distanceM!!, 1e-9)
                val track = client.track(summary.tripId)
                assertTrue("points ${track.points.size} vs strides ${summary.nav.strides}", track.points.size >= summary.nav.strides.toInt())
                assertTrue("placed by the simulated GPS", track.placed)
                assertNotNull(track.points.last().latDeg)

                // GPX parses, with one trkpt per stride in the first track.
                val gpx = client.export(summary.tripId, ExportFormat.GPX)
                val doc = DocumentBuilderFactory.newInstance().newDocumentBuilder().parse(gpx.byteInputStream())
                assertEquals("gpx", doc.documentElement.tagName)
                val trkpts = doc.getElementsByTagName("trkpt").length
                assertTrue("trkpts $trkpts", trkpts >= track.points.size)
                val file = File(dir, "trip.geojson")
                client.exportToFile(summary.tripId, ExportFormat.GEO_JSON, file.path)
                assertTrue(file.readText().contains("FeatureCollection"))
                val png = client.plotPng(summary.tripId)
                assertEquals(0x89.toByte(), png[0])
                assertEquals('P'.code.toByte(), png[1])
                assertTrue(client.linkEvents(summary.tripId).isEmpty())
                assertTrue(client.gpsFixes(summary.tripId).isNotEmpty())

                // Reprocess with another method adds a track; delete removes the trip.
                val re = client.reprocess(summary.tripId, NavMethod.INS_ZUPT)
                assertEquals(NavMethod.INS_ZUPT, re.method)
                assertEquals(2, client.trip(summary.tripId).tracks.size)
                client.delete(summary.tripId)
                assertEquals(0L, client.tripCount())
            }
        }

    @Test fun errorsArriveAsTypedExceptionsWithReadableMessages() =
        runBlocking {
            PlasysClient.open(dir.path).use { client ->
                try {
                    client.trip(424242)
                    fail("no exception")
                } catch (e: PlasysException.TripNotFound) {
                    assertEquals("trip 424242 not found", e.message)
                }
                try {
                    client.listTrips(0, 0)
                    fail("no exception")
                } catch (e: PlasysException.InvalidInput) {
                    assertEquals("invalid input: page size must be 1..=10000, got 0", e.message)
                }
                try {
                    client.exportToFile(1, ExportFormat.GPX, File(dir, "x.gpx").path)
                    fail("no exception")
                } catch (e: PlasysException.TripNotFound) {
                    assertEquals("trip 1 not found", e.message)
                }
                try {
                    client.liveTrip(simulated(-5.0, 10.0)).toList()
                    fail("no exception")
                } catch (e: PlasysException.InvalidInput) {
                    assertTrue(e.message!!, e.message!!.startsWith("invalid input: the simulator refused the walk"))
                }
            }
            val notDb = File(dir, "other")
            notDb.mkdirs()
            File(notDb, "plasys.db").writeText("this is not a database, just text long enough to be read as one")
            try {
                Plasys.open(notDb.path).close()
                fail("no exception")
            } catch (e: PlasysException.NotAPlasysDatabase) {
                assertTrue(e.message!!, e.message!!.startsWith("not a PLASYS database"))
            }
        }

    @Test fun aSecondLiveTripIsRefused() {
        Plasys.open(dir.path).use { p ->
            val first = p.startLiveTrip(simulated(200.0, 5.0), Counting())
            try {
                p.startLiveTrip(simulated(10.0, 10.0), Counting())
                fail("second trip started")
            } catch (e: PlasysException.AlreadyRecording) {
                assertEquals(
                    "a live trip is already being recorded (trip ${first.tripId()}): stop it before starting another",
                    e.message,
                )
            }
            assertEquals(first.tripId(), p.liveTrip()!!.tripId())
            // Some walking (navigation needs the still start), then stop.
            assertFalse(first.waitWalkFinished(1.5))
            first.stop()
            try {
                first.stop()
                fail("stopped twice")
            } catch (e: PlasysException.Closed) {
                assertEquals("live trip is closed", e.message)
            }
            try {
                first.pushGpsNow(48.0, 11.0, 500.0, 5.0)
                fail("GPS into a stopped trip")
            } catch (e: PlasysException.Closed) {
            }
            // Now another one may start.
            val second = p.startLiveTrip(simulated(5.0, 50.0), Counting())
            assertTrue(second.waitWalkFinished(60.0))
            second.stop()
            first.close()
            second.close()
            assertEquals(2UL, p.tripCount())
        }
    }

    // A stop that fails must end the flow with its error: collectors (an app's live screen)
    // used to wait forever for a Stopped that never came. Stopping at once, before the foot's
    // still start (0.5 s) was recorded, is a stop the library cannot navigate.
    @Test(timeout = 120_000)
    fun aStopThatFailsEndsTheFlowWithTheStopsError() =
        runBlocking {
            PlasysClient.open(dir.path).use { client ->
                var stopError: Exception? = null
                var tripId = -1L
                val seen = mutableListOf<LiveEvent>()
                val flowError =
                    try {
                        client.liveTrip(simulated(30.0, 1.0)).collect { ev ->
                            seen += ev
                            if (ev is LiveEvent.Started) {
                                tripId = ev.control.tripId
                                launch {
                                    try {
                                        ev.control.stop()
                                    } catch (e: PlasysException) {
                                        stopError = e
                                    }
                                }
                            }
                        }
                        null
                    } catch (e: PlasysException) {
                        e
                    }
                val err = stopError ?: throw AssertionError("the stop right after the start did not fail; events: $seen")
                assertTrue("stop failed with ${err.javaClass.name}: ${err.message}", err is PlasysException.Unprocessable)
                assertTrue("the flow ended with the stop's error, got $flowError", flowError === err)
                assertTrue("no Stopped after a failed stop", seen.none { it is LiveEvent.Stopped })
                // Nothing recorded is lost, and the next trip can start.
                val kept = client.trip(tripId)
                assertEquals(TripStatus.INTERRUPTED, kept.trip.status)
                client.liveTrip(simulated(5.0, 50.0)).collect { ev ->
                    if (ev is LiveEvent.Started) {
                        launch {
                            assertTrue(ev.control.awaitWalkFinished(60.0))
                            ev.control.stop()
                        }
                    }
                }
                assertEquals(2L, client.tripCount())
            }
        }

    // The same for a guided calibration walk finished before anything could be navigated.
    @Test(timeout = 120_000)
    fun aCalibrationFinishThatFailsEndsTheFlowWithTheFinishsError() =
        runBlocking {
            PlasysClient.open(dir.path).use { client ->
                var finishError: Exception? = null
                val seen = mutableListOf<CalibrationEvent>()
                val flowError =
                    try {
                        client.calibrationWalk(simulated(30.0, 1.0)).collect { ev ->
                            seen += ev
                            if (ev is CalibrationEvent.Started) {
                                launch {
                                    try {
                                        ev.control.finish()
                                    } catch (e: PlasysException) {
                                        finishError = e
                                    }
                                }
                            }
                        }
                        null
                    } catch (e: PlasysException) {
                        e
                    }
                val err = finishError ?: throw AssertionError("the finish right after the start did not fail; events: $seen")
                assertTrue("finish failed with ${err.javaClass.name}: ${err.message}", err is PlasysException.Unprocessable)
                assertTrue("the flow ended with the finish's error, got $flowError", flowError === err)
                assertTrue("no Finished after a failed finish", seen.none { it is CalibrationEvent.Finished })
                assertFalse("nothing learned", client.profile().calibrated)
            }
        }

    @Test fun aThousandListenerCallsWhileTheTestThreadCallsTheApi() {
        Plasys.open(dir.path).use { p ->
            val counting = Counting()
            val trip = p.startLiveTrip(simulated(150.0, 25.0, 5UL), counting)
            var apiCalls = 0
            while (trip.isRecording() && !trip.waitWalkFinished(0.001)) {
                assertEquals(1, p.listTrips(0UL, 10u).size)
                p.trip(trip.tripId())
                apiCalls++
            }
            val summary = trip.stop()
            trip.close()
            val calls = counting.total()
            println(
                "measured: ${summary.positionsDelivered} positions, notification -> Kotlin listener " +
                    "p50 ${summary.listenerLatencyP50Us} us, p99 ${summary.listenerLatencyP99Us} us",
            )
            assertTrue("listener calls $calls", calls >= 1000)
            assertTrue("API calls during the trip $apiCalls", apiCalls > 10)
            assertEquals(summary.positionsDelivered.toInt(), counting.positions.get())
            assertEquals(summary.nav.steps.toInt(), counting.lastSteps.get())
            assertEquals(summary.nav.distanceM, counting.lastDistance, 0.0)
        }
    }

    @Test fun calibrationWalksOnTheSimulatedModuleProduceAProfile() {
        Plasys.open(dir.path).use { p ->
            assertFalse(p.profile().calibrated)
            // Known-distance walk: a 40 m simulated walk on a 40 m track.
            val trip = p.startLiveTrip(simulated(40.0, 50.0, 9UL), Counting())
            assertTrue(trip.waitWalkFinished(60.0))
            val s = trip.stop()
            val profile = p.calibrateKnownDistance(s.tripId, 40.0, 0.1)
            assertTrue(profile.calibrated)
            assertEquals(1u, profile.walks)
            assertEquals(1u, p.profile().walks)
            try {
                p.calibrateKnownDistance(s.tripId, 5.0, 0.1)
                fail("5 m track accepted")
            } catch (e: PlasysException.InvalidInput) {
                assertTrue(e.message!!, e.message!!.contains("true_distance_m"))
            }
            // Guided walk on the same simulated module: accepted, it teaches that module's profile.
            val updates = AtomicInteger()
            val walk =
                p.startCalibrationWalk(
                    simulated(400.0, 40.0, 7UL),
                    object : CalibrationListener {
                        override fun onProgress(progress: CalibrationProgress) {
                            updates.incrementAndGet()
                        }
                    },
                )
            assertTrue(walk.waitWalkFinished(120.0))
            val outcome = walk.finish()
            assertTrue("the walk was refused: $outcome", outcome is CalibrationOutcome.Calibrated)
            val taught = (outcome as CalibrationOutcome.Calibrated).profile
            assertEquals(2u, taught.walks)
            assertEquals(s.deviceId, taught.module)
            assertEquals(s.deviceId, p.profile().module)
            assertEquals(2u, p.profile(s.deviceId).walks)
            assertFalse(p.profile("0011223344556677").calibrated)
            assertTrue("progress updates ${updates.get()}", updates.get() > 50)
            assertFalse(p.resetProfile().calibrated)
            assertFalse(p.profile().calibrated)
            walk.close()
            trip.close()
        }
    }

    @Test fun aCalibrationWalkWithoutGpsIsRefusedWithItsReason() =
        runBlocking {
            PlasysClient.open(dir.path).use { client ->
                val source = ModuleSource.Simulated(SimulatedWalk(60.0, 3UL, 50.0, false, SimulatedFaults()))
                val events = mutableListOf<CalibrationEvent>()
                client.calibrationWalk(source).collect { ev ->
                    events += ev
                    if (ev is CalibrationEvent.Started) {
                        launch {
                            assertTrue(ev.control.awaitWalkFinished(60.0))
                            ev.control.finish()
                        }
                    }
                }
                val last = events.last()
                assertTrue("last is Finished: $last", last is CalibrationEvent.Finished)
                val outcome = (last as CalibrationEvent.Finished).outcome
                assertTrue("refused: $outcome", outcome is CalibrationOutcome.Refused)
                assertEquals("no usable GPS fix", (outcome as CalibrationOutcome.Refused).reason)
                assertEquals(1u, client.profile().walksRefused)
                assertFalse(client.profile().calibrated)
            }
        }

    @Test fun liveGpsFusionChangesStateAndPlacesTheTrip() =
        runBlocking {
            PlasysClient.open(dir.path).use { client ->
                // Good simulated GPS for 150 s, then an outage to the end of the 500 m walk.
                val source =
                    ModuleSource.Simulated(
                        SimulatedWalk(500.0, 11UL, 40.0, true, SimulatedFaults(), gpsUntilS = 150.0),
                    )
                val events = mutableListOf<LiveEvent>()
                client.liveTrip(source).collect { ev ->
                    events += ev
                    if (ev is LiveEvent.Started) {
                        launch {
                            assertTrue(ev.control.awaitWalkFinished(120.0))
                            ev.control.stop()
                        }
                    }
                }
                val kinds = mutableListOf<String>()
                events.filterIsInstance<LiveEvent.GpsState>().forEach {
                    val k =
                        when (it.status.fusion) {
                            is FusionState.Off -> "off"
                            is FusionState.Waiting -> "waiting"
                            is FusionState.Fusing -> "fusing"
                            is FusionState.Coasting -> "coasting"
                        }
                    if (kinds.lastOrNull() != k) kinds += k
                }
                assertEquals(listOf("off", "waiting", "fusing", "coasting"), kinds)
                val summary = (events.last() as LiveEvent.Stopped).summary
                assertTrue(summary.fused)
                assertTrue("accepted ${summary.gpsAccepted}", summary.gpsAccepted > 100u)
                val last = events.filterIsInstance<LiveEvent.Position>().last().position
                assertNotNull("placed on Earth", last.latDeg)
                assertEquals(summary.nav.distanceM, last.distanceM, 0.0)
                assertEquals(summary.nav.distanceM, client.listTrips(0, 1).first().distanceM!!, 0.0)
            }
        }

    @Test fun objectsClosedTwiceOrUsedAfterCloseFailCleanly() {
        val client = PlasysClient.openBlocking(dir.path)
        client.close()
        client.close()
        try {
            runBlocking { client.tripCount() }
            fail("used after close")
        } catch (e: PlasysException.Closed) {
            assertEquals("PLASYS is closed", e.message)
        }
        val p = Plasys.open(dir.path)
        p.shutdown()
        p.shutdown()
        assertFalse(p.isOpen())
        try {
            p.tripCount()
            fail("used after shutdown")
        } catch (e: PlasysException.Closed) {
            assertEquals("PLASYS is closed", e.message)
        }
        p.close()
        p.close()
        try {
            p.tripCount()
            fail("used after close")
        } catch (e: IllegalStateException) {
            assertTrue(e.message!!, e.message!!.contains("destroyed"))
        }
    }
}

/** Counts listener calls (from the Rust thread). */
class Counting : LiveTripListener {
    val positions = AtomicInteger()
    val other = AtomicInteger()
    val lastSteps = AtomicInteger()

    @Volatile var lastDistance = 0.0

    fun total() = positions.get() + other.get()

    override fun onPosition(position: LivePosition) {
        positions.incrementAndGet()
        lastDistance = position.distanceM
    }

    override fun onStep(step: LiveStep) {
        other.incrementAndGet()
        lastSteps.set(step.steps.toInt())
    }

    override fun onLinkStatus(status: LinkStatusRecord) {
        other.incrementAndGet()
    }

    override fun onGpsFix(fix: GpsFixRecord) {
        other.incrementAndGet()
    }

    override fun onGpsStatus(status: GpsStatus) {
        other.incrementAndGet()
    }
}

/** Runs the tests and ends with `N passed, N failed`. */
fun main() {
    val core = JUnitCore()
    core.addListener(
        object : RunListener() {
            override fun testFailure(failure: Failure) {
                println("FAILED ${failure.description.methodName}: ${failure.message}")
                println(failure.trace.lines().take(12).joinToString("\n"))
            }
        },
    )
    val result = core.run(BindingsTest::class.java, ScanTest::class.java)
    val failed = result.failureCount
    println("kotlin: ${result.runCount - failed} passed, $failed failed")
    System.exit(if (failed == 0) 0 else 1)
}
