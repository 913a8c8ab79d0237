package org.plasys.demo.library

import kotlinx.coroutines.launch
import kotlinx.coroutines.runBlocking
import org.junit.After
import org.junit.Assert.assertEquals
import org.junit.Assert.assertFalse
import org.junit.Assert.assertNull
import org.junit.Assert.assertTrue
import org.junit.Rule
import org.junit.Test
import org.junit.rules.Timeout
import org.plasys.demo.state.AppError
import org.plasys.demo.state.CalibratePresenter
import org.plasys.demo.state.CalibrationKind
import org.plasys.demo.state.CalibrationOutcome
import org.plasys.demo.state.CalibrationPhase
import org.plasys.demo.state.CalibrationProgress
import org.plasys.demo.state.CalibrationState
import org.plasys.demo.state.InMemorySettings
import org.plasys.demo.state.PhoneFix
import org.plasys.demo.state.TripSource

/** The calibrate screen's state on the real library, simulated module (demo mode). */
class CalibratePresenterTest {
    private val lib = LibraryFixture()

    /** A hang fails the test instead of the whole CI run. */
    @get:Rule
    val timeout: Timeout = Timeout.seconds(180)

    @After
    fun tearDown() = lib.close()

    private val settings = InMemorySettings(demoMode = true)

    private fun presenter(source: TripSource.Simulated) =
        CalibratePresenter(lib.gateway, settings, lib.clock, lib.scope, source)

    /** Runs the walk until the simulated module has delivered it, then presses Finish. */
    private fun walkToTheEnd(cal: CalibratePresenter): CalibrationState.Done {
        lib.await(cal.state, timeoutS = 120.0, what = "the simulated walk's end") {
            it is CalibrationState.Walking && it.demoWalkOver
        }
        runBlocking { cal.finish()?.join() ?: throw AssertionError("finish() did nothing while walking: ${cal.state.value}") }
        return cal.state.value as? CalibrationState.Done ?: throw AssertionError("not done: ${cal.state.value}")
    }

    private fun progressOf(seen: List<CalibrationState>): List<CalibrationProgress> =
        seen.mapNotNull { (it as? CalibrationState.Walking)?.progress }.distinct()

    @Test
    fun theKnownDistanceWalkTeachesTheProfileTheScreenShowsAndResetClearsIt() {
        val cal = presenter(quick(distanceM = 40.0, seed = 9))
        runBlocking { cal.load().join() }
        val before = cal.state.value as CalibrationState.Intro
        assertTrue("a fresh install is not calibrated: ${before.profile}", before.profile?.isDefault == true)
        assertNull("no reset offered", before.profile?.takeIf { !it.isDefault })

        val seen = lib.record(cal.state)
        cal.startKnownDistance("40")
        lib.await(cal.state, what = "walking") { it is CalibrationState.Walking && it.progress != null }
        val done = walkToTheEnd(cal)
        val accepted = done.outcome as? CalibrationOutcome.Accepted ?: throw AssertionError("refused: ${done.outcome}")
        assertEquals(CalibrationKind.KnownDistance(40.0), done.kind)
        assertEquals("the demo module is remembered", accepted.profile.moduleId, settings.demoModuleId)
        assertEquals("a device id", 16, accepted.profile.moduleId.length)
        assertTrue(accepted.profile.calibrated)
        assertEquals(1, accepted.profile.walks)
        assertTrue("the summary names the walk: ${accepted.summary}", accepted.summary.contains("40 m"))

        // Progress: distance walked only grows, toward the 40 m, and the instruction follows it.
        val progress = progressOf(seen)
        assertTrue("progress shown while walking: ${progress.size}", progress.size >= 5)
        assertTrue(progress.zipWithNext().all { (a, b) -> b.distanceM >= a.distanceM - 1e-9 && b.tS >= a.tS })
        assertTrue(progress.all { it.fractionDone in 0.0..1.0 })
        assertTrue("the walk reaches about its end: ${progress.last()}", progress.last().fractionDone > 0.8)
        assertEquals(CalibrationPhase.WALKING, progress.first().phase)
        assertTrue(progress.any { it.instruction.startsWith("Keep walking") })

        // Back on the intro, the screen shows the profile the walk taught.
        runBlocking { cal.load().join() }
        val shown = (cal.state.value as CalibrationState.Intro).profile ?: throw AssertionError("no profile shown")
        assertFalse(shown.isDefault)
        assertEquals(accepted.profile.distanceScale, shown.distanceScale, 1e-12)
        assertTrue("a plausible scale: ${shown.distanceScale}", shown.distanceScale in 0.8..1.25)
        assertTrue("the details say what was learned: ${shown.details}", shown.details.any { it.startsWith("Distance scale at a") })
        assertTrue("the turn gain is shown: ${shown.details}", shown.details.any { it.startsWith("Turn gain:") })

        // Reset: only after confirmation.
        cal.askReset()
        assertTrue((cal.state.value as CalibrationState.Intro).confirmingReset)
        cal.cancelReset()
        assertNull("declined: nothing reset", cal.confirmReset())
        assertFalse((cal.state.value as CalibrationState.Intro).profile!!.isDefault)
        cal.askReset()
        runBlocking { cal.confirmReset()?.join() ?: throw AssertionError("confirmed reset did nothing") }
        val reset = cal.state.value as CalibrationState.Intro
        assertTrue("reset: ${reset.profile}", reset.profile?.isDefault == true)
        assertTrue("the library agrees", runBlocking { lib.gateway.profile(settings.demoModuleId) }.isDefault)
    }

    @Test
    fun aDemoGuidedWalkCalibratesTheSimulatedModuleAndTheScreenShowsIt() {
        // The library's own guided walk on the simulated module: 400 m with its simulated GPS.
        val cal = presenter(quick(distanceM = 400.0, seed = 7).copy(pace = 20.0))
        val seen = lib.record(cal.state)
        cal.startGuided()
        val done = walkToTheEnd(cal)
        val accepted = done.outcome as? CalibrationOutcome.Accepted ?: throw AssertionError("refused: ${done.outcome}")
        assertTrue(accepted.profile.calibrated)
        assertEquals(accepted.profile.moduleId, settings.demoModuleId)
        val progress = progressOf(seen)
        assertTrue("progress while walking: ${progress.size}", progress.size >= 20)
        assertTrue("time and good-GPS metres only grow", progress.zipWithNext().all { (a, b) -> b.tS >= a.tS && b.distanceM >= a.distanceM - 1e-9 })
        assertTrue("the walk got its GPS: ${progress.last()}", progress.last().distanceM > 200.0 && progress.last().usableFixes > 50)
        assertTrue("the scale's sigma is shown", progress.last().scaleSigma != null)
        assertTrue("the bar moved: ${progress.map { it.fractionDone }.distinct().size} values", progress.last().fractionDone > 0.5)
        assertTrue("the bar never goes past 100 %", progress.all { it.fractionDone in 0.0..1.0 })
        assertTrue("the walker is told to walk: ${progress.map { it.phase }.distinct()}", progress.any { it.phase == CalibrationPhase.WALKING })
        runBlocking { cal.load().join() }
        val shown = (cal.state.value as CalibrationState.Intro).profile ?: throw AssertionError("no profile shown")
        assertTrue("the screen shows the calibrated demo module: $shown", shown.calibrated && !shown.inherited)
        assertEquals(accepted.profile.moduleId, shown.moduleId)
        assertEquals(accepted.profile.walks, shown.walks)
    }

    @Test
    fun aGuidedWalkWithoutGpsIsRefusedAndTheScreenSaysWhy() {
        // A module with no GPS of its own and no phone fix: nothing to calibrate against.
        val cal = presenter(quick(distanceM = 60.0, seed = 7).copy(feedGps = false))
        val seen = lib.record(cal.state)
        cal.startGuided()
        val done = walkToTheEnd(cal)
        val refused = done.outcome as? CalibrationOutcome.Refused ?: throw AssertionError("not refused: ${done.outcome}")
        assertTrue("the reason names GPS: ${refused.reasons}", refused.reasons.single().contains("GPS"))
        val progress = progressOf(seen)
        assertTrue("progress arrived while walking", progress.isNotEmpty())
        assertTrue("never past the GPS check: ${progress.map { it.phase }.distinct()}", progress.all { it.phase == CalibrationPhase.CHECKING_GPS })
        assertTrue(progress.all { it.usableFixes == 0 && it.distanceM == 0.0 && it.fractionDone == 0.0 })
        runBlocking { cal.load().join() }
        val profile = (cal.state.value as CalibrationState.Intro).profile!!
        assertTrue("the profile is unchanged", profile.isDefault)
        assertEquals("the refused walk is counted", 1, profile.walksRefused)
    }

    @Test
    fun poorPhoneGpsIsShownWhileWalkingAndTheRefusalSaysWhy() {
        val cal = presenter(quick(distanceM = 60.0, seed = 7).copy(feedGps = false))
        val seen = lib.record(cal.state)
        cal.startGuided()
        lib.await(cal.state, what = "walking") { it is CalibrationState.Walking }
        // The phone's GPS under trees: a fix every 0.25 s (the walk runs at 8x), 35 m accuracy.
        val feeding = lib.scope.launch {
            var i = 0
            while (true) {
                val s = cal.state.value
                if (s !is CalibrationState.Walking || s.demoWalkOver) break
                cal.onPhoneLocation(PhoneFix(lib.clock.elapsedRealtimeNanos(), 41.1780 + i * 2e-5, -8.6080, 120.0, 35.0))
                i++
                Thread.sleep(250)
            }
        }
        val done = walkToTheEnd(cal)
        runBlocking { feeding.join() }
        val refused = done.outcome as? CalibrationOutcome.Refused ?: throw AssertionError("not refused: ${done.outcome}")
        assertTrue("the reason names GPS: ${refused.reasons}", refused.reasons.single().contains("GPS"))
        val progress = progressOf(seen)
        val said = progress.flatMap { listOf(it.instruction) + it.notes }.distinct()
        assertTrue("the walker was told GPS is poor: $said", said.any { it.startsWith("GPS is poor") })
    }

    @Test
    fun aDistanceThatIsNotOneIsRefusedBeforeAnyWalk() {
        val cal = presenter(quick(distanceM = 40.0, seed = 9))
        runBlocking { cal.load().join() }
        for (typed in listOf("", "abc", "5", "12000", "NaN")) {
            assertNull(typed, cal.startKnownDistance(typed))
            val s = cal.state.value as CalibrationState.Intro
            val e = s.error as? AppError.InvalidInput ?: throw AssertionError("$typed: ${s.error}")
            assertTrue(e.message, e.message.contains("20 to 5000"))
        }
        assertEquals("no trip was recorded", 0, runBlocking { lib.gateway.listTrips(10, 0) }.size)
    }

    private companion object {
        /** A simulated walk at 8x real time, without link faults. */
        fun quick(distanceM: Double, seed: Long) =
            LibraryFixture.quickWalk(distanceM = distanceM).copy(seed = seed)
    }
}
