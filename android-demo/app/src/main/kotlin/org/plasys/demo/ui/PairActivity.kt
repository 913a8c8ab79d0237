package org.plasys.demo.ui

import android.bluetooth.BluetoothAdapter
import android.content.Intent
import android.net.Uri
import android.os.Bundle
import android.provider.Settings
import android.widget.LinearLayout
import kotlinx.coroutines.CoroutineScope
import kotlinx.coroutines.flow.combine
import org.plasys.demo.platform.AndroidPermissionSource
import org.plasys.demo.state.AppPermission
import org.plasys.demo.state.ErrorAction
import org.plasys.demo.state.PairPresenter
import org.plasys.demo.state.PairState
import org.plasys.demo.state.PermissionFlow
import org.plasys.demo.state.PermissionState
import org.plasys.demo.state.ScanState

/**
 * The pair screen: first the permission flow (an explanation before each system prompt, a way
 * forward after a denial, Bluetooth off), then scanning with names and signal strength, pair,
 * forget and demo mode.
 */
class PairActivity : ScreenActivity() {
    private lateinit var flow: PermissionFlow
    private var asked: PermissionState.Asking? = null
    private val body by lazy { column().apply { setPadding(0, 0, 0, 0) } }

    override fun onCreate(savedInstanceState: Bundle?) {
        super.onCreate(savedInstanceState)
        title = "Shoe module"
        flow = PermissionFlow(AndroidPermissionSource(this) { this }, app.settings)
        root.addAll(label("Shoe module", TextSize.TITLE, bold = true), body)
    }

    override fun onResume() {
        super.onResume()
        flow.refresh() // back from the settings screen or the Bluetooth request
        app.pair.load()
    }

    override fun observe(scope: CoroutineScope) {
        scope.render(combine(flow.state, app.pair.state) { p, s -> p to s }) { (p, s) -> show(p, s) }
    }

    private fun show(p: PermissionState, s: PairState) {
        body.removeAllViews()
        when (p) {
            PermissionState.NotStarted -> body.addAll(label("Checking permissions…"))
            is PermissionState.Explain -> {
                body.addAll(
                    label(p.step.explanation),
                    button("Continue", "Continue to the system's permission request") { flow.proceed() },
                )
                if (!p.step.required) body.addAll(button("Not now", "Continue without this permission") { flow.skip() })
                else body.addAll(button("Use demo mode", "Use the simulated shoe module instead") { flow.useDemoMode() })
            }
            is PermissionState.Asking -> {
                body.addAll(label("Waiting for your answer…"))
                if (asked !== p) { // once per prompt, not on every re-render
                    asked = p
                    requestPermissions(p.step.permissions.map { it.manifestName }.toTypedArray(), REQUEST_PERMISSIONS)
                }
            }
            is PermissionState.Denied -> {
                body.addAll(label("Permission not granted. ${p.step.withoutIt}"))
                if (p.canAskAgain) {
                    body.addAll(button("Ask again", "Ask for the permission again") { flow.proceed() })
                } else {
                    body.addAll(
                        label("Android will not ask again: allow it in the app's settings.", TextSize.SMALL),
                        button("Open settings", "Open this app's settings to allow the permission") {
                            startActivity(
                                Intent(Settings.ACTION_APPLICATION_DETAILS_SETTINGS, Uri.fromParts("package", packageName, null)),
                            )
                        },
                    )
                }
                if (!p.step.required) body.addAll(button("Continue without", "Continue without this permission") { flow.skip() })
                else body.addAll(button("Use demo mode", "Use the simulated shoe module instead") { flow.useDemoMode() })
            }
            PermissionState.BluetoothOff -> body.addAll(
                label("Bluetooth is off."),
                button("Turn on Bluetooth", "Ask Android to turn Bluetooth on") {
                    startActivityForResult(Intent(BluetoothAdapter.ACTION_REQUEST_ENABLE), REQUEST_BLUETOOTH)
                },
                button("Use demo mode", "Use the simulated shoe module instead") { flow.useDemoMode() },
            )
            PermissionState.NoBluetooth -> body.addAll(
                label("This phone has no Bluetooth LE. Demo mode runs the whole app on a simulated module."),
                button("Use demo mode", "Use the simulated shoe module") { flow.useDemoMode() },
            )
            PermissionState.LocationServicesOff -> body.addAll(
                label("On this Android version, finding Bluetooth devices needs Location switched on."),
                button("Open location settings", "Open the system's location settings") {
                    startActivity(Intent(Settings.ACTION_LOCATION_SOURCE_SETTINGS))
                },
            )
            is PermissionState.Ready -> showPairing(s)
        }
    }

    private fun showPairing(s: PairState) {
        if (s.demoMode) {
            body.addAll(
                label("Demo mode: trips and calibration walks run on the simulated shoe module."),
                button("Use a real module", "Leave demo mode and pair a shoe module") {
                    app.pair.setDemoMode(false)
                    flow.useRealModule()
                },
            )
            return
        }
        body.addAll(
            label(s.paired?.let { "Paired: ${it.name ?: "PLASYS module"} (${it.id})" } ?: "No module paired", bold = true),
        )
        s.paired?.let { m ->
            body.addAll(
                button("Forget", "Forget the paired module ${m.name ?: m.id}") {
                    confirm("Forget module?", "Its trips are kept.", "Forget", { app.pair.forget() }, {})
                },
            )
        }
        s.error?.let { e ->
            body.addAll(
                errorBox(e) {
                    when (e.action) {
                        ErrorAction.ENABLE_BLUETOOTH -> flow.refresh()
                        ErrorAction.USE_DEMO_MODE -> flow.useDemoMode()
                        ErrorAction.GRANT_PERMISSIONS -> flow.refresh()
                        else -> app.pair.dismissError()
                    }
                },
            )
        }
        when (val scan = s.scan) {
            is ScanState.Scanning -> {
                body.addAll(
                    label("Scanning… ${scan.found.size} found"),
                    button("Stop scanning", "Stop scanning for modules") { app.pair.stopScan() },
                )
                foundList(scan.found, s.busy)
            }
            is ScanState.Idle -> {
                body.addAll(button("Scan", "Scan for shoe modules nearby") { app.pair.scan() })
                foundList(scan.found, s.busy)
            }
        }
        body.addAll(button("Use demo mode", "Use the simulated shoe module instead") { flow.useDemoMode() })
    }

    private fun foundList(found: List<org.plasys.demo.state.FoundModule>, busy: Boolean) {
        for (m in found) {
            val row = LinearLayout(this).apply { orientation = LinearLayout.VERTICAL }
            val signal = PairPresenter.signalLabel(m.rssiDbm)
            row.addView(label("${m.name ?: "PLASYS module"} · $signal\n${m.id}"))
            row.addView(
                button("Pair", "Pair with ${m.name ?: m.id}, $signal") { app.pair.pair(m) }.apply { isEnabled = !busy },
            )
            body.addAll(row)
        }
    }

    override fun onRequestPermissionsResult(requestCode: Int, permissions: Array<out String>, grantResults: IntArray) {
        if (requestCode != REQUEST_PERMISSIONS) return
        val byName = AppPermission.entries.associateBy { it.manifestName }
        val result = permissions.indices.mapNotNull { i ->
            byName[permissions[i]]?.let { it to (grantResults.getOrNull(i) == android.content.pm.PackageManager.PERMISSION_GRANTED) }
        }.toMap()
        flow.onPromptResult(result)
    }

    override fun onActivityResult(requestCode: Int, resultCode: Int, data: Intent?) {
        if (requestCode == REQUEST_BLUETOOTH) flow.refresh()
    }

    private companion object {
        const val REQUEST_PERMISSIONS = 1
        const val REQUEST_BLUETOOTH = 2
    }
}
