package org.plasys.demo.service

import android.app.Notification
import android.app.NotificationChannel
import android.app.NotificationManager
import android.app.PendingIntent
import android.app.Service
import android.content.Context
import android.content.Intent
import android.content.pm.ServiceInfo
import android.os.Build
import android.os.IBinder
import android.os.PowerManager
import kotlinx.coroutines.CoroutineScope
import kotlinx.coroutines.Dispatchers
import kotlinx.coroutines.Job
import kotlinx.coroutines.SupervisorJob
import kotlinx.coroutines.cancel
import kotlinx.coroutines.launch
import org.plasys.demo.PlasysApp
import org.plasys.demo.platform.GpsFeed
import org.plasys.demo.state.Format
import org.plasys.demo.state.LiveState
import org.plasys.demo.ui.LiveActivity

/**
 * Records a live trip in the foreground (type connectedDevice, plus location when precise
 * location is granted), so it survives the screen turning off and the app going to the
 * background. Its notification shows the distance and a Stop button. The trip itself is the
 * [org.plasys.demo.state.LivePresenter]'s; this service keeps the process in the foreground,
 * feeds it the phone's GPS, and ends when the trip ends.
 */
class RecordingService : Service() {
    private val scope = CoroutineScope(SupervisorJob() + Dispatchers.Main.immediate)
    private var watcher: Job? = null
    private var gps: GpsFeed? = null
    private var wakeLock: PowerManager.WakeLock? = null
    private var lastShownM = -1L

    private val app: PlasysApp get() = application as PlasysApp

    override fun onBind(intent: Intent?): IBinder? = null

    override fun onStartCommand(intent: Intent?, flags: Int, startId: Int): Int {
        when (intent?.action) {
            ACTION_STOP -> {
                app.live.stop()
                return START_NOT_STICKY
            }
            else -> begin()
        }
        // Not sticky: after the process is killed the trip is kept as interrupted (its frames
        // are committed) and the user starts a new one; a restarted service could not resume it.
        return START_NOT_STICKY
    }

    private fun begin() {
        ensureChannel(this)
        val feed = GpsFeed(this) { app.live.onPhoneLocation(it) }
        gps = feed
        val withLocation = feed.permitted()
        val notification = notification("Starting…")
        if (Build.VERSION.SDK_INT >= Build.VERSION_CODES.Q) {
            var types = ServiceInfo.FOREGROUND_SERVICE_TYPE_CONNECTED_DEVICE
            if (withLocation) types = types or ServiceInfo.FOREGROUND_SERVICE_TYPE_LOCATION
            startForeground(NOTIFICATION_ID, notification, types)
        } else {
            startForeground(NOTIFICATION_ID, notification)
        }
        // The BLE callbacks and the Rust threads keep running with the screen off only while the CPU is awake.
        wakeLock = getSystemService(PowerManager::class.java)
            ?.newWakeLock(PowerManager.PARTIAL_WAKE_LOCK, "plasys:recording")
            ?.apply { acquire(MAX_TRIP_MS) }
        if (withLocation) feed.start()
        if (!app.live.isActive) app.live.start()
        watcher?.cancel()
        watcher = scope.launch {
            app.live.state.collect { s ->
                when (s) {
                    is LiveState.Starting -> update("Connecting to the shoe module…")
                    is LiveState.Recording -> {
                        val m = s.trip.distanceM.toLong()
                        if (m != lastShownM) {
                            lastShownM = m
                            update("${Format.metres(s.trip.distanceM)} · ${Format.duration(s.trip.durationS)} · ${s.trip.link.label}")
                        }
                    }
                    is LiveState.Stopping -> update("Saving the trip…")
                    is LiveState.Finished, is LiveState.Failed, is LiveState.Idle -> finish()
                }
            }
        }
    }

    private fun update(text: String) {
        getSystemService(NotificationManager::class.java)?.notify(NOTIFICATION_ID, notification(text))
    }

    private fun notification(text: String): Notification {
        val open = PendingIntent.getActivity(
            this, 0, Intent(this, LiveActivity::class.java), PendingIntent.FLAG_IMMUTABLE,
        )
        val stop = PendingIntent.getService(
            this, 1, Intent(this, RecordingService::class.java).setAction(ACTION_STOP), PendingIntent.FLAG_IMMUTABLE,
        )
        val stopAction = Notification.Action.Builder(null, "Stop", stop).build()
        return Notification.Builder(this, CHANNEL_ID)
            .setSmallIcon(android.R.drawable.ic_menu_mylocation)
            .setContentTitle("Recording a trip")
            .setContentText(text)
            .setOngoing(true)
            .setOnlyAlertOnce(true)
            .setCategory(Notification.CATEGORY_WORKOUT)
            .setContentIntent(open)
            .addAction(stopAction)
            .build()
    }

    private fun finish() {
        gps?.stop()
        gps = null
        wakeLock?.takeIf { it.isHeld }?.release()
        wakeLock = null
        stopForeground(STOP_FOREGROUND_REMOVE)
        stopSelf()
    }

    override fun onDestroy() {
        gps?.stop()
        wakeLock?.takeIf { it.isHeld }?.release()
        scope.cancel()
        super.onDestroy()
    }

    companion object {
        private const val CHANNEL_ID = "recording"
        private const val NOTIFICATION_ID = 1
        private const val ACTION_STOP = "org.plasys.demo.STOP_TRIP"

        /** The wake lock's safety limit, ms (12 h: longer than any walk). */
        private const val MAX_TRIP_MS = 12L * 3600 * 1000

        /** Starts recording in the foreground (from a visible Activity, as Android 12+ requires). */
        fun start(context: Context) {
            context.startForegroundService(Intent(context, RecordingService::class.java))
        }

        /** Stops the trip (the service ends itself once it is stored). */
        fun stop(context: Context) {
            context.startService(Intent(context, RecordingService::class.java).setAction(ACTION_STOP))
        }

        private fun ensureChannel(context: Context) {
            val nm = context.getSystemService(NotificationManager::class.java) ?: return
            if (nm.getNotificationChannel(CHANNEL_ID) != null) return
            nm.createNotificationChannel(
                NotificationChannel(CHANNEL_ID, "Trip recording", NotificationManager.IMPORTANCE_LOW).apply {
                    description = "The trip being recorded: distance and a Stop button"
                },
            )
        }
    }
}
