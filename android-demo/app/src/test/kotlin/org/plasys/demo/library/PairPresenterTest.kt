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
        // A machine with no system D-Bus (a build machine, CI outside its mock BlueZ).
        assumeTrue(
            "a system bus is present: this test is for machines without Bluetooth",
            System.getenv("DBUS_SYSTEM_BUS_ADDRESS") == null && !File("/run/dbus/system_bus_socket").exists(),
        )
        val pair = PairPresenter(lib.gateway, InMemorySettings(), lib.scope)
        runBlocking { pair.scan(timeoutS = 1.0).join() }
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
    fun modulesAreListedStrongestFirstWithTheSignalInWords() {
        val found = listOf(FoundModule("b", "far", -90), FoundModule("a", "near", -45), FoundModule("c", null, null))
        assertEquals(listOf("a", "b", "c"), PairPresenter.sortByStrength(found).map { it.id })
        assertEquals("strong signal (-45 dBm)", PairPresenter.signalLabel(-45))
        assertEquals("weak signal (-90 dBm)", PairPresenter.signalLabel(-90))
        assertEquals("signal unknown", PairPresenter.signalLabel(null))
    }
}
