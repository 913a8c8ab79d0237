package org.plasys.demo.state

/**
 * What went wrong, in terms of what the user can do about it. The gateway maps the library's
 * exceptions (one class per variant of the library's error enum) to these in one place; the
 * message is the library's, written for people.
 */
sealed class AppError(override val message: String) : Exception(message) {
    /** Bluetooth is switched off: offer the system's "turn on Bluetooth" request. */
    class BluetoothOff(message: String) : AppError(message)

    /** The phone has no usable Bluetooth: offer demo mode. */
    class BluetoothUnavailable(message: String) : AppError(message)

    /** A Bluetooth permission is missing: back to the permission flow. */
    class PermissionDenied(message: String) : AppError(message)

    /** The module (paired or chosen) is not in range: check it is on, scan again. */
    class ModuleNotFound(message: String) : AppError(message)

    /** The device is not a usable PLASYS module. */
    class WrongDevice(message: String) : AppError(message)

    /** No module is paired: go to the pair screen. */
    class NotPaired(message: String) : AppError(message)

    /** A live trip is already being recorded: show it. */
    class AlreadyRecording(message: String, val tripId: Long?) : AppError(message)

    /** The trip no longer exists (deleted elsewhere): refresh the list. */
    class TripNotFound(message: String, val tripId: Long?) : AppError(message)

    /** The database is locked by another writer: retry. */
    class DatabaseBusy(message: String) : AppError(message)

    /** The database is damaged, not ours, or from a newer app: nothing is overwritten. */
    class DatabaseUnusable(message: String) : AppError(message)

    /** A value the user gave is out of range (the message says which and what is allowed). */
    class InvalidInput(message: String) : AppError(message)

    /** A file could not be read or written. */
    class Io(message: String) : AppError(message)

    /**
     * The recording could not be navigated (e.g. stopped before the foot's still start): its
     * data is kept, the trip is listed as interrupted and can be reprocessed from History.
     */
    class Unprocessable(message: String) : AppError(message)

    /** Anything else the library reported (link failure, navigation failure, internal). */
    class Other(message: String) : AppError(message)

    /** What the screen offers for this error. */
    val action: ErrorAction
        get() = when (this) {
            is BluetoothOff -> ErrorAction.ENABLE_BLUETOOTH
            is BluetoothUnavailable -> ErrorAction.USE_DEMO_MODE
            is PermissionDenied -> ErrorAction.GRANT_PERMISSIONS
            is ModuleNotFound, is WrongDevice, is NotPaired -> ErrorAction.PAIR
            is AlreadyRecording -> ErrorAction.SHOW_LIVE_TRIP
            is DatabaseBusy -> ErrorAction.RETRY
            is TripNotFound -> ErrorAction.REFRESH
            is Unprocessable -> ErrorAction.SHOW_HISTORY
            is DatabaseUnusable, is InvalidInput, is Io, is Other -> ErrorAction.DISMISS
        }
}

/** The one way forward a screen offers with an error. */
enum class ErrorAction(val label: String) {
    ENABLE_BLUETOOTH("Turn on Bluetooth"),
    USE_DEMO_MODE("Use demo mode"),
    GRANT_PERMISSIONS("Grant permissions"),
    PAIR("Pair a module"),
    SHOW_LIVE_TRIP("Show the trip being recorded"),
    RETRY("Try again"),
    REFRESH("Refresh"),
    SHOW_HISTORY("Open the history"),
    DISMISS("OK"),
}

/** Runs [block], turning any failure into an [AppError] (a library error not yet mapped is kept as [AppError.Other]). */
internal inline fun <T> catching(block: () -> T): Result<T> =
    try {
        Result.success(block())
    } catch (e: AppError) {
        Result.failure(e)
    } catch (e: kotlinx.coroutines.CancellationException) {
        throw e
    } catch (e: Exception) {
        Result.failure(AppError.Other(e.message ?: e.javaClass.simpleName))
    }

/** The [AppError] inside a failed [Result]. */
internal fun Result<*>.appError(): AppError? = exceptionOrNull() as? AppError
