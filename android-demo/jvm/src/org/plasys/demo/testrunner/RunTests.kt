package org.plasys.demo.testrunner

import org.junit.runner.Description
import org.junit.runner.JUnitCore
import org.junit.runner.Request
import org.junit.runner.notification.Failure
import org.junit.runner.notification.RunListener
import java.io.File
import kotlin.system.exitProcess

/**
 * Runs every JUnit 4 test class found under the directory given as the first argument, prints
 * one line per test and ends with `android-demo: N passed, N failed[, N skipped]` (the line CI
 * reads). Exits 1 when a test failed or no test ran.
 */
fun main(args: Array<String>) {
    val root = File(args.firstOrNull() ?: error("usage: RunTests CLASSES_DIR"))
    val classes = root.walkTopDown()
        .filter { it.isFile && it.name.endsWith("Test.class") && '$' !in it.name }
        .map { it.relativeTo(root).path.removeSuffix(".class").replace(File.separatorChar, '.') }
        .sorted()
        .map { Class.forName(it) }
        .toList()
    var passed = 0
    var skipped = 0
    val failures = mutableListOf<Failure>()
    val core = JUnitCore()
    core.addListener(object : RunListener() {
        private var currentDone = false
        override fun testStarted(description: Description) {
            currentDone = false
        }
        override fun testFailure(failure: Failure) {
            currentDone = true
            failures += failure
            println("FAIL  ${failure.description.displayName}")
        }
        override fun testAssumptionFailure(failure: Failure) {
            currentDone = true
            skipped++
            println("SKIP  ${failure.description.displayName}: ${failure.message}")
        }
        override fun testIgnored(description: Description) {
            skipped++
            println("SKIP  ${description.displayName}")
        }
        override fun testFinished(description: Description) {
            if (!currentDone) {
                passed++
                println("ok    ${description.displayName}")
            }
        }
    })
    for (c in classes) core.run(Request.aClass(c))
    for (f in failures) {
        println("\n---- ${f.description.displayName}")
        println(f.trace)
    }
    // A class-level failure (@BeforeClass, a constructor) has no testFinished: it counts once.
    val failed = failures.map { it.description }.distinct().size
    val tail = if (skipped > 0) ", $skipped skipped" else ""
    println("android-demo: $passed passed, $failed failed$tail")
    exitProcess(if (failed > 0 || passed == 0) 1 else 0)
}
