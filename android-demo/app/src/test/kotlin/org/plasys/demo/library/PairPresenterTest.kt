package org.plasys.demo.library

import kotlinx.coroutines.runBlocking
import org.junit.After
import org.junit.Assert.assertEquals
import org.junit.Assert.assertFalse
import org.junit.Assert.assertNull
import org.junit.Assert.assertTrue
import org.junit.Assume.assumeTrue
import org.junit.Rule
import org.junit.Test
import org.junit.rules.Timeout
import org.plasys.demo.state.AppError
import org.plasys.demo.state.ErrorAction
import org.plasys.demo.state.FoundModule
import org.plasys.demo.state.InMemorySettings
import org.plasys.demo.state.PairPresenter
import org.plasys.demo.state.ScanState
import java.io.File

/** The pair screen on the real library (no Bluetooth on a build machine). */
class PairPresenterTest {
    private val lib = LibraryFixture()

    /** A hang (a trip that never stops) fails the test instead of the whole CI run. */
    @get:Rule
    val timeout: Timeout = Timeout.seconds(120)

    @After
    fun tearDown() = lib.close()

    @Test
    fun nothingIsPairedOnAFreshInstallAndDemoModeIsRemembered() {
        val settings = InMemorySettings()
        val pair = PairPresenter(lib.gateway, settings, lib.scope)
        runBlocking { pair.load().join() }
        assertNull(pair.state.value.paired)
        assertNull(pair.state.value.error)
        pair.setDemoMode(true)
        assertTrue(settings.demoMode)
        assertTrue(pair.state.value.demoMode)
    }

    @Test
    fun aScanWithoutBluetoothEndsWithAnErrorThatOffersAWayForward() {
        // No Bluetooth: either no system D-Bus at all (a build machine), or check.sh's private
        // bus with the mock BlueZ and no adapter. A developer machine's real BlueZ is skipped.
        val mock = if (MockBluez.available) MockBluez.startOrSkip("aScanWithoutBluetooth") else null
        assumeTrue(
            "the machine's own system bus is present: this test is for machines without Bluetooth",
            mock != null || (System.getenv("DBUS_SYSTEM_BUS_ADDRESS") == null && !File("/run/dbus/system_bus_socket").exists()),
        )
        val pair = PairPresenter(lib.gateway, InMemorySettings(), lib.scope)
        mock.use { runBlocking { pair.scan(timeoutS = 1.0).join() } }
        val s = pair.state.value
        assertEquals(ScanState.Idle(emptyList()), s.scan)
        val e = s.error ?: throw AssertionError("no error after a scan without Bluetooth")
        assertTrue(e.toString(), e is AppError.BluetoothUnavailable || e is AppError.BluetoothOff)
        assertTrue(e.action == ErrorAction.USE_DEMO_MODE || e.action == ErrorAction.ENABLE_BLUETOOTH)
        assertFalse("the message is for people, not a field dump: ${e.message}", e.message.contains("reason="))
        pair.dismissError()
        assertNull(pair.state.value.error)
    }

    @Test
    fun scannedModulesAppearOneByOneWithNameAndSignalStrongestFirst() {
        val mock = MockBluez.startOrSkip("scannedModulesAppearOneByOne") ?: return
        mock.use {
            mock.cmd("adapter hci0")
            mock.cmd("device AA:BB:CC:DD:EE:31 PLASYS-Left plasys 00")
            mock.cmd("rssi AA:BB:CC:DD:EE:31 -72")
            mock.cmd("device AA:BB:CC:DD:EE:33 Headphones other")
            val pair = PairPresenter(lib.gateway, InMemorySettings(), lib.scope)
            val t0 = System.nanoTime()
            val job = pair.scan(timeoutS = 30.0)
            val first = lib.await(pair.state, timeoutS = 15.0, what = "the first module") {
                (it.scan as? ScanState.Scanning)?.found?.isNotEmpty() == true
            }
            val one = (first.scan as ScanState.Scanning).found
            assertEquals("only the PLASYS module, as soon as it is seen", listOf("AA:BB:CC:DD:EE:31"), one.map { it.id })
            assertEquals("PLASYS-Left", one[0].name)
            assertEquals(-72, one[0].rssiDbm)
            assertEquals("fair signal (-72 dBm)", PairPresenter.signalLabel(one[0].rssiDbm))
            // A second module turns up while scanning: it is added to the list, which stays
            // ordered by signal strength (as first seen).
            mock.cmd("device AA:BB:CC:DD:EE:32 PLASYS-Right plasys 00")
            val both = lib.await(pair.state, timeoutS = 15.0, what = "the second module") {
                ((it.scan as? ScanState.Scanning)?.found?.size ?: 0) >= 2
            }
            val two = (both.scan as ScanState.Scanning).found
            assertEquals(setOf("AA:BB:CC:DD:EE:31", "AA:BB:CC:DD:EE:32"), two.map { it.id }.toSet())
            assertTrue("strongest first: $two", two.zipWithNext().all { (a, b) -> (a.rssiDbm ?: Int.MIN_VALUE) >= (b.rssiDbm ?: Int.MIN_VALUE) })
            assertTrue("PLASYS-Right is in the list: $two", two.any { it.name == "PLASYS-Right" })
            val tookS = (System.nanoTime() - t0) / 1e9
            assertTrue("streamed, long before the 30 s scan ends: $tookS s", tookS < 25.0)
            // Stop: the list stays, no error.
            pair.stopScan()
            runBlocking { job.join() }
            val end = pair.state.value
            assertEquals(two.map { it.id }.toSet(), (end.scan as ScanState.Idle).found.map { it.id }.toSet())
            assertNull(end.error)
        }
    }

    @Test
    fun modulesAreListedStrongestFirstWithTheSignalInWords() {
        val found = listOf(FoundModule("b", "far", -90), FoundModule("a", "near", -45), FoundModule("c", null, null))
        assertEquals(listOf("a", "b", "c"), PairPresenter.sortByStrength(found).map { it.id })
        assertEquals("strong signal (-45 dBm)", PairPresenter.signalLabel(-45))
        assertEquals("weak signal (-90 dBm)", PairPresenter.signalLabel(-90))
        assertEquals("signal unknown", PairPresenter.signalLabel(null))
    }
}
