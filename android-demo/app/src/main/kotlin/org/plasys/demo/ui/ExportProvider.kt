package org.plasys.demo.ui

import android.content.ContentProvider
import android.content.ContentValues
import android.content.Context
import android.database.Cursor
import android.database.MatrixCursor
import android.net.Uri
import android.os.ParcelFileDescriptor
import android.provider.OpenableColumns
import org.plasys.demo.state.ExportedTrip
import java.io.File
import java.io.FileNotFoundException

/**
 * Serves exported trips to the app the user shares them with (read-only, one directory in the
 * cache, granted per share). The framework's own ContentProvider: AndroidX's FileProvider is
 * not available to this build.
 */
class ExportProvider : ContentProvider() {
    override fun onCreate(): Boolean = true

    override fun openFile(uri: Uri, mode: String): ParcelFileDescriptor {
        if (mode != "r") throw SecurityException("exports are read-only, asked for mode $mode")
        return ParcelFileDescriptor.open(fileFor(uri), ParcelFileDescriptor.MODE_READ_ONLY)
    }

    override fun query(uri: Uri, projection: Array<out String>?, selection: String?, args: Array<out String>?, sort: String?): Cursor {
        val f = fileFor(uri)
        val cols = projection ?: arrayOf(OpenableColumns.DISPLAY_NAME, OpenableColumns.SIZE)
        return MatrixCursor(cols, 1).apply {
            addRow(cols.map { if (it == OpenableColumns.SIZE) f.length() else if (it == OpenableColumns.DISPLAY_NAME) f.name else null })
        }
    }

    override fun getType(uri: Uri): String = when (uri.lastPathSegment?.substringAfterLast('.')) {
        "gpx" -> "application/gpx+xml"
        "geojson" -> "application/geo+json"
        else -> "application/octet-stream"
    }

    override fun insert(uri: Uri, values: ContentValues?): Uri? = null
    override fun delete(uri: Uri, selection: String?, args: Array<out String>?): Int = 0
    override fun update(uri: Uri, values: ContentValues?, selection: String?, args: Array<out String>?): Int = 0

    private fun fileFor(uri: Uri): File {
        val name = uri.lastPathSegment ?: throw FileNotFoundException("no file in $uri")
        val dir = dir(context ?: throw FileNotFoundException("provider not attached"))
        val f = File(dir, name)
        // Only plain names inside the exports directory.
        if (f.parentFile?.canonicalPath != dir.canonicalPath || !f.isFile) throw FileNotFoundException("no export named $name")
        return f
    }

    companion object {
        private fun dir(context: Context) = File(context.cacheDir, "exports").apply { mkdirs() }

        /** Writes [file] to the exports directory and returns its content URI. */
        fun write(context: Context, file: ExportedTrip): Uri {
            File(dir(context), file.fileName).writeText(file.text)
            return Uri.Builder().scheme("content").authority("${context.packageName}.exports").appendPath(file.fileName).build()
        }
    }
}
