package org.plasys.demo.state

import org.junit.Assert.assertEquals
import org.junit.Assert.assertFalse
import org.junit.Assert.assertTrue
import org.junit.Test

/** A phone whose answers the test sets; the system prompt is simulated by [answer]. */
private class FakePhone(
    override val sdkInt: Int,
    var bluetooth: BluetoothAdapterState = BluetoothAdapterState.ON,
    var locationOn: Boolean = true,
) : PermissionSource {
    val granted = mutableSetOf<AppPermission>()
    val rationale = mutableSetOf<AppPermission>()
    val prompted = mutableListOf<List<AppPermission>>()

    override fun isGranted(permission: AppPermission) = permission in granted
    override fun shouldShowRationale(permission: AppPermission) = permission in rationale
    override fun bluetooth() = bluetooth
    override fun locationServicesOn() = locationOn

    /** The system dialog for [flow]'s current Asking step: grants or denies all its permissions. */
    fun answer(flow: PermissionFlow, grant: Boolean, dontAskAgain: Boolean = false) {
        val asking = flow.state.value as PermissionState.Asking
        prompted += asking.step.permissions
        asking.step.permissions.forEach {
            if (grant) granted += it else if (dontAskAgain) rationale -= it else rationale += it
        }
        flow.onPromptResult(asking.step.permissions.associateWith { grant })
    }
}

private fun PermissionFlow.explaining(): PermissionStep.Kind =
    (state.value as? PermissionState.Explain)?.step?.kind
        ?: throw AssertionError("expected an explanation, got ${state.value}")

class PermissionFlowTest {
    @Test
    fun android14AsksNearbyDevicesThenLocationThenNotificationsEachAfterAnExplanation() {
        val phone = FakePhone(sdkInt = 34)
        val flow = PermissionFlow(phone, InMemorySettings())
        assertEquals(PermissionState.NotStarted, flow.state.value)
        flow.refresh()
        assertEquals(PermissionStep.Kind.NEARBY_DEVICES, flow.explaining())
        assertTrue(phone.prompted.isEmpty()) // nothing asked before the explanation is read
        flow.proceed()
        phone.answer(flow, grant = true)
        assertEquals(PermissionStep.Kind.LOCATION, flow.explaining())
        flow.proceed()
        phone.answer(flow, grant = true)
        assertEquals(PermissionStep.Kind.NOTIFICATIONS, flow.explaining())
        flow.proceed()
        phone.answer(flow, grant = true)
        assertEquals(PermissionState.Ready(emptySet(), demoMode = false), flow.state.value)
        assertEquals(
            listOf(
                listOf(AppPermission.BLUETOOTH_SCAN, AppPermission.BLUETOOTH_CONNECT),
                listOf(AppPermission.FINE_LOCATION, AppPermission.COARSE_LOCATION),
                listOf(AppPermission.POST_NOTIFICATIONS),
            ),
            phone.prompted,
        )
    }

    @Test
    fun android11NeedsLocationForScanningAndNoNearbyDevicesOrNotificationPrompt() {
        val plan = PermissionFlow.planFor(sdkInt = 30, demoMode = false)
        assertEquals(listOf(PermissionStep.Kind.LOCATION), plan.map { it.kind })
        assertTrue("location is what lets a scan see the module before Android 12", plan[0].required)
        val android12 = PermissionFlow.planFor(sdkInt = 31, demoMode = false)
        assertEquals(
            listOf(PermissionStep.Kind.NEARBY_DEVICES, PermissionStep.Kind.LOCATION),
            android12.map { it.kind },
        )
        assertFalse("from Android 12 location only feeds GPS", android12[1].required)
    }

    @Test
    fun alreadyGrantedPermissionsAreNotAskedAgain() {
        val phone = FakePhone(sdkInt = 33)
        phone.granted += AppPermission.entries
        val flow = PermissionFlow(phone, InMemorySettings())
        flow.refresh()
        assertEquals(PermissionState.Ready(emptySet(), demoMode = false), flow.state.value)
        assertTrue(phone.prompted.isEmpty())
    }

    @Test
    fun deniedNearbyDevicesCanBeAskedAgainWhileTheSystemStillShowsItsDialog() {
        val phone = FakePhone(sdkInt = 34)
        val flow = PermissionFlow(phone, InMemorySettings())
        flow.refresh()
        flow.proceed()
        phone.answer(flow, grant = false)
        val denied = flow.state.value as PermissionState.Denied
        assertEquals(PermissionStep.Kind.NEARBY_DEVICES, denied.step.kind)
        assertTrue(denied.canAskAgain)
        assertTrue(denied.step.withoutIt.contains("Demo mode"))
        flow.skip() // a required step cannot be skipped
        assertEquals(denied, flow.state.value)
        flow.proceed()
        phone.answer(flow, grant = true)
        assertEquals(PermissionStep.Kind.LOCATION, flow.explaining())
    }

    @Test
    fun permanentDenialLeadsToSettingsAndTheFlowResumesWhenTheUserComesBack() {
        val phone = FakePhone(sdkInt = 34)
        val flow = PermissionFlow(phone, InMemorySettings())
        flow.refresh()
        flow.proceed()
        phone.answer(flow, grant = false, dontAskAgain = true)
        val denied = flow.state.value as PermissionState.Denied
        assertFalse("the system will not show its dialog again: the way forward is Settings", denied.canAskAgain)
        flow.proceed() // no system prompt can be shown
        assertEquals(denied, flow.state.value)
        // The user grants it in the app's settings screen and comes back.
        phone.granted += listOf(AppPermission.BLUETOOTH_SCAN, AppPermission.BLUETOOTH_CONNECT)
        flow.refresh()
        assertEquals(PermissionStep.Kind.LOCATION, flow.explaining())
    }

    @Test
    fun optionalStepsCanBeSkippedAndAreRememberedAsSkipped() {
        val phone = FakePhone(sdkInt = 34)
        phone.granted += listOf(AppPermission.BLUETOOTH_SCAN, AppPermission.BLUETOOTH_CONNECT)
        val flow = PermissionFlow(phone, InMemorySettings())
        flow.refresh()
        assertEquals(PermissionStep.Kind.LOCATION, flow.explaining())
        flow.skip() // "not now" before the prompt
        assertEquals(PermissionStep.Kind.NOTIFICATIONS, flow.explaining())
        flow.proceed()
        phone.answer(flow, grant = false)
        flow.skip() // "continue without" after a denial
        assertEquals(
            PermissionState.Ready(
                setOf(PermissionStep.Kind.LOCATION, PermissionStep.Kind.NOTIFICATIONS),
                demoMode = false,
            ),
            flow.state.value,
        )
        flow.refresh() // coming back to the screen does not nag again
        assertTrue(flow.state.value is PermissionState.Ready)
    }

    @Test
    fun anInterruptedPromptGoesBackToTheExplanation() {
        val phone = FakePhone(sdkInt = 34)
        val flow = PermissionFlow(phone, InMemorySettings())
        flow.refresh()
        flow.proceed()
        flow.refresh() // the activity resumed while the dialog is up: nothing changes
        assertTrue(flow.state.value is PermissionState.Asking)
        flow.onPromptResult(emptyMap())
        assertEquals(PermissionStep.Kind.NEARBY_DEVICES, flow.explaining())
    }

    @Test
    fun bluetoothOffIsReportedAfterThePermissionsAndClearsWhenSwitchedOn() {
        val phone = FakePhone(sdkInt = 34, bluetooth = BluetoothAdapterState.OFF)
        phone.granted += AppPermission.entries
        val flow = PermissionFlow(phone, InMemorySettings())
        flow.refresh()
        assertEquals(PermissionState.BluetoothOff, flow.state.value)
        phone.bluetooth = BluetoothAdapterState.ON // the system's enable request was accepted
        flow.refresh()
        assertTrue(flow.state.value is PermissionState.Ready)
    }

    @Test
    fun beforeAndroid12TheLocationSettingMustBeOnToScan() {
        val phone = FakePhone(sdkInt = 29, locationOn = false)
        phone.granted += listOf(AppPermission.FINE_LOCATION, AppPermission.COARSE_LOCATION)
        val flow = PermissionFlow(phone, InMemorySettings())
        flow.refresh()
        assertEquals(PermissionState.LocationServicesOff, flow.state.value)
        phone.locationOn = true
        flow.refresh()
        assertTrue(flow.state.value is PermissionState.Ready)
    }

    @Test
    fun demoModeNeedsNoBluetoothAndWorksOnAPhoneWithoutIt() {
        val phone = FakePhone(sdkInt = 34, bluetooth = BluetoothAdapterState.ABSENT)
        val settings = InMemorySettings()
        val flow = PermissionFlow(phone, settings)
        flow.refresh()
        flow.proceed()
        phone.answer(flow, grant = false)
        flow.useDemoMode() // the way forward the denial offers
        assertTrue(settings.demoMode)
        assertEquals(PermissionStep.Kind.NOTIFICATIONS, flow.explaining())
        flow.skip()
        assertEquals(PermissionState.Ready(setOf(PermissionStep.Kind.NOTIFICATIONS), demoMode = true), flow.state.value)
        flow.useRealModule()
        assertEquals(PermissionStep.Kind.NEARBY_DEVICES, flow.explaining())
        phone.granted += listOf(AppPermission.BLUETOOTH_SCAN, AppPermission.BLUETOOTH_CONNECT)
        phone.granted += listOf(AppPermission.FINE_LOCATION, AppPermission.COARSE_LOCATION)
        flow.refresh()
        assertEquals(PermissionState.NoBluetooth, flow.state.value)
    }
}
