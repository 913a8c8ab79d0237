<?xml version="1.0" encoding="utf-8"?>
<!--
  PLASYS demo app. Permissions by Android version (what the app asks for at run time and why is
  in state/Permissions.kt and README.md):
  - Android 12+: BLUETOOTH_SCAN (neverForLocation: scans are not used to locate the user) and
    BLUETOOTH_CONNECT; precise location only for feeding the phone's GPS into trips.
  - Android 8-11: BLUETOOTH / BLUETOOTH_ADMIN (install time) and location, which the platform
    requires for BLE scan results.
  - Android 13+: POST_NOTIFICATIONS for the recording notification.
  - Android 14+: the foreground service types' permissions.
-->
<manifest xmlns:android="http://schemas.android.com/apk/res/android"
    xmlns:tools="http://schemas.android.com/tools">

    <!-- Demo mode (the simulated module) runs without Bluetooth or GPS hardware. -->
    <uses-feature android:name="android.hardware.bluetooth_le" android:required="false" />
    <uses-feature android:name="android.hardware.location.gps" android:required="false" />

    <uses-permission android:name="android.permission.BLUETOOTH" android:maxSdkVersion="30" />
    <uses-permission android:name="android.permission.BLUETOOTH_ADMIN" android:maxSdkVersion="30" />
    <uses-permission
        android:name="android.permission.BLUETOOTH_SCAN"
        android:usesPermissionFlags="neverForLocation"
        tools:targetApi="s" />
    <uses-permission android:name="android.permission.BLUETOOTH_CONNECT" />
    <uses-permission android:name="android.permission.ACCESS_FINE_LOCATION" />
    <uses-permission android:name="android.permission.ACCESS_COARSE_LOCATION" />
    <uses-permission android:name="android.permission.POST_NOTIFICATIONS" />
    <uses-permission android:name="android.permission.FOREGROUND_SERVICE" />
    <uses-permission android:name="android.permission.FOREGROUND_SERVICE_CONNECTED_DEVICE" />
    <uses-permission android:name="android.permission.FOREGROUND_SERVICE_LOCATION" />
    <uses-permission android:name="android.permission.WAKE_LOCK" />

    <application
        android:name=".PlasysApp"
        android:allowBackup="false"
        android:icon="@android:drawable/ic_menu_mylocation"
        android:label="PLASYS"
        android:supportsRtl="true"
        android:theme="@android:style/Theme.Material.Light.DarkActionBar">

        <activity
            android:name=".ui.MainActivity"
            android:exported="true">
            <intent-filter>
                <action android:name="android.intent.action.MAIN" />
                <category android:name="android.intent.category.LAUNCHER" />
            </intent-filter>
        </activity>
        <activity android:name=".ui.PairActivity" android:exported="false" android:label="Shoe module" />
        <activity
            android:name=".ui.LiveActivity"
            android:exported="false"
            android:label="Live trip"
            android:launchMode="singleTop" />
        <activity android:name=".ui.HistoryActivity" android:exported="false" android:label="History" />
        <activity android:name=".ui.TripDetailActivity" android:exported="false" android:label="Trip" />
        <activity android:name=".ui.CalibrateActivity" android:exported="false" android:label="Calibrate" />

        <!-- Records a trip with the screen off; connectedDevice for the shoe module, location for GPS. -->
        <service
            android:name=".service.RecordingService"
            android:exported="false"
            android:foregroundServiceType="connectedDevice|location" />

        <!-- Exported trips (GPX, GeoJSON), readable only by the app a share grants. -->
        <provider
            android:name=".ui.ExportProvider"
            android:authorities="${applicationId}.exports"
            android:exported="false"
            android:grantUriPermissions="true" />
    </application>
</manifest>
