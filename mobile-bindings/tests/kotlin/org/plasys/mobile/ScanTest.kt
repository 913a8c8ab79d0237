// JVM tests of the streaming scan (PlasysClient.scanEvents / modulesFound) against a mock BlueZ:
// test-bindings.sh starts a private D-Bus system bus and points DBUS_SYSTEM_BUS_ADDRESS at it
// (libdbus reads it once per process, so it is set before the JVM starts); this test starts the
// mock BlueZ on it (tests/support/mock_bluez.py, path in PLASYS_MOCK_BLUEZ) and drives it.
package org.plasys.mobile

import kotlinx.coroutines.channels.Channel
import kotlinx.coroutines.flow.first
import kotlinx.coroutines.flow.toList
import kotlinx.coroutines.launch
import kotlinx.coroutines.runBlocking
import kotlinx.coroutines.withTimeout
import org.junit.After
import org.junit.Assert.assertEquals
import org.junit.Assert.assertFalse
import org.junit.Assert.assertTrue
import org.junit.Assert.fail
import org.junit.Before
import org.junit.Test
import org.plasys.mobile.ffi.PlasysException
import java.io.BufferedReader
import java.io.Closeable
import java.io.File
import java.io.InputStreamReader
import java.io.OutputStreamWriter
import java.nio.file.Files

/** The scriptable mock BlueZ (one command per line, answers `ok ...` or `err ...`). */
class MockBluez private constructor(
    private val process: Process,
) : Closeable {
    private val input = OutputStreamWriter(process.outputStream)
    private val output = BufferedReader(InputStreamReader(process.inputStream))

    init {
        val first = output.readLine()
        check(first == "ready") { "mock_bluez.py did not start: $first" }
    }

    fun cmd(line: String): String {
        input.write(line + "\n")
        input.flush()
        val answer = output.readLine() ?: error("mock_bluez.py exited")
        check(answer.startsWith("ok")) { "mock command '$line' failed: $answer" }
        return answer.removePrefix("ok").trim()
    }

    override fun close() {
        runCatching { cmd("quit") }
        if (!process.waitFor(5, java.util.concurrent.TimeUnit.SECONDS)) process.destroyForcibly()
    }

    companion object {
        /** The mock, or null (with the reason printed) where test-bindings.sh could not set it up. */
        fun startOrSkip(test: String): MockBluez? {
            val script = System.getenv("PLASYS_MOCK_BLUEZ")
            if (script == null || System.getenv("DBUS_SYSTEM_BUS_ADDRESS") == null) {
                val why = "no mock BlueZ (dbus-daemon or python3-dbusmock missing)"
                if (System.getenv("CI") != null) fail("$why, but CI must run $test")
                println("SKIP $test: $why")
                return null
            }
            val p =
                ProcessBuilder(System.getenv("PLASYS_MOCK_PYTHON") ?: "python3", script)
                    .redirectError(ProcessBuilder.Redirect.INHERIT)
                    .start()
            return MockBluez(p)
        }
    }
}

class ScanTest {
    private lateinit var dir: File

    @Before fun setUp() {
        dir = Files.createTempDirectory("plasys-kt-scan").toFile()
    }

    @After fun tearDown() {
        dir.deleteRecursively()
    }

    @Test fun scanStreamsModulesAsTheyAppearAndTypedErrorsFailTheFlow() {
        val mock = MockBluez.startOrSkip("scanStreamsModulesAsTheyAppearAndTypedErrorsFailTheFlow") ?: return
        mock.use {
            PlasysClient.openBlocking(dir.path).use { p ->
                runBlocking {
                    // No adapter: the flow fails with the typed exception, nothing emitted.
                    try {
                        p.scanEvents(2.0).toList()
                        fail("scan without an adapter")
                    } catch (e: PlasysException.BluetoothUnavailable) {
                        assertTrue(e.message!!, e.message!!.contains("adapter"))
                    }
                    mock.cmd("adapter hci0")
                    mock.cmd("device AA:BB:CC:DD:EE:21 PLASYS-Left plasys 00")
                    mock.cmd("device AA:BB:CC:DD:EE:23 Headphones other")

                    // Modules arrive one by one, long before the 30 s timeout.
                    val seen = Channel<ScanEvent>(Channel.UNLIMITED)
                    val t0 = System.nanoTime()
                    val job = launch { p.scanEvents(30.0).collect { seen.send(it) } }
                    val first = withTimeout(10_000) { seen.receive() }
                    assertTrue("$first", first is ScanEvent.Found)
                    first as ScanEvent.Found
                    assertEquals("AA:BB:CC:DD:EE:21", first.module.id)
                    assertEquals("PLASYS-Left", first.module.name)
                    mock.cmd("device AA:BB:CC:DD:EE:22 PLASYS-Right plasys 00")
                    val second = withTimeout(10_000) { seen.receive() }
                    assertTrue("$second", second is ScanEvent.Found)
                    assertEquals("AA:BB:CC:DD:EE:22", (second as ScanEvent.Found).module.id)
                    // Cancelling the collection stops the scan.
                    job.cancel()
                    job.join()
                    val tookS = (System.nanoTime() - t0) / 1e9
                    assertTrue("streamed, not at the timeout: $tookS s", tookS < 20.0)

                    // A scan that runs out ends with Finished (both modules, no headphones).
                    val events = withTimeout(20_000) { p.scanEvents(0.5).toList() }
                    val last = events.last()
                    assertTrue("$last", last is ScanEvent.Finished)
                    last as ScanEvent.Finished
                    assertFalse(last.end.stoppedEarly)
                    assertEquals(
                        setOf("AA:BB:CC:DD:EE:21", "AA:BB:CC:DD:EE:22"),
                        last.end.modules.map { it.id }.toSet(),
                    )
                    assertEquals(2, events.count { it is ScanEvent.Found })
                    val ids = withTimeout(20_000) { p.modulesFound(0.5).toList() }.map { it.id }
                    assertEquals(2, ids.size)
                    // first() cancels the flow after one module: the 10 s scan ends at once.
                    val t1 = System.nanoTime()
                    val one = withTimeout(20_000) { p.modulesFound(10.0).first() }
                    assertTrue(one.id, one.id in setOf("AA:BB:CC:DD:EE:21", "AA:BB:CC:DD:EE:22"))
                    assertTrue((System.nanoTime() - t1) / 1e9 < 8.0)

                    // Bluetooth off: typed.
                    mock.cmd("power hci0 off")
                    try {
                        p.scanEvents(1.0).toList()
                        fail("scan with Bluetooth off")
                    } catch (e: PlasysException.BluetoothOff) {
                        assertEquals("Bluetooth is switched off", e.message)
                    }
                }
            }
        }
    }
}
