package org.plasys.demo.library

import org.junit.Assert.fail
import java.io.BufferedReader
import java.io.Closeable
import java.io.InputStreamReader
import java.io.OutputStreamWriter
import java.util.concurrent.TimeUnit

/**
 * The repository's scriptable mock BlueZ (`tests/support/mock_bluez.py`, python3-dbusmock) on
 * the private system bus `check.sh` starts (`DBUS_SYSTEM_BUS_ADDRESS`, read by the library's
 * D-Bus client once per process). One command per line; the mock answers `ok ...` or `err ...`.
 */
class MockBluez private constructor(private val process: Process) : Closeable {
    private val input = OutputStreamWriter(process.outputStream)
    private val output = BufferedReader(InputStreamReader(process.inputStream))

    init {
        val first = output.readLine()
        check(first == "ready") { "mock_bluez.py did not start: $first" }
    }

    /** Sends one command; fails unless the mock answers `ok`. */
    fun cmd(line: String): String {
        input.write(line + "\n")
        input.flush()
        val answer = output.readLine() ?: error("mock_bluez.py exited")
        check(answer.startsWith("ok")) { "mock command '$line' failed: $answer" }
        return answer.removePrefix("ok").trim()
    }

    override fun close() {
        runCatching { cmd("quit") }
        if (!process.waitFor(5, TimeUnit.SECONDS)) process.destroyForcibly()
    }

    companion object {
        /** Whether check.sh set up the private bus and the mock. */
        val available: Boolean
            get() = System.getenv("PLASYS_MOCK_BLUEZ") != null && System.getenv("DBUS_SYSTEM_BUS_ADDRESS") != null

        /**
         * The mock, or null (with the reason printed) where check.sh could not set it up; under
         * CI that is a failure.
         */
        fun startOrSkip(test: String): MockBluez? {
            if (!available) {
                val why = "no mock BlueZ (dbus-daemon or python3-dbusmock missing)"
                if (System.getenv("CI") != null) fail("$why, but CI must run $test")
                org.junit.Assume.assumeTrue("$test: $why", false)
            }
            val p = ProcessBuilder(System.getenv("PLASYS_MOCK_PYTHON") ?: "python3", System.getenv("PLASYS_MOCK_BLUEZ"))
                .redirectError(ProcessBuilder.Redirect.INHERIT)
                .start()
            return MockBluez(p)
        }
    }
}
