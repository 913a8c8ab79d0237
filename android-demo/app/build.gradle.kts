// The PLASYS demo app. What it builds, in order (ferrostar / application-services pattern):
//  1. cargoHostBuild: the library for this computer (target/debug/libplasys_mobile.so): the
//     bindings are generated from it, and the JVM unit tests load it through JNA;
//  2. generateUniffiBindings: `uniffi-bindgen generate --library` -> build/generated/uniffi;
//  3. buildCargoNdk<Variant> (cargo-ndk plugin): libplasys_mobile.so per ABI into
//     src/main/jniLibs/<abi>/ (git-ignored), release profile for release builds;
//  4. the app's Kotlin, the bindings' idiomatic layer (mobile-bindings/kotlin), and btleplug's
//     Android Java classes (com.nonpolynomial.btleplug.*, io.github.gedgygedgy.rust.*), found
//     in the cargo registry through `cargo metadata`.
import groovy.json.JsonSlurper
import org.gradle.internal.os.OperatingSystem

plugins {
    alias(libs.plugins.android.application)
    alias(libs.plugins.kotlin.android)
    alias(libs.plugins.cargo.ndk)
}

/** The Cargo workspace: two levels up (android-demo/app -> repository root). */
val workspace: File = rootProject.projectDir.parentFile
val hostLibDir: File = workspace.resolve("target/debug")
val hostLib: File = hostLibDir.resolve(
    when {
        OperatingSystem.current().isMacOsX -> "libplasys_mobile.dylib"
        OperatingSystem.current().isWindows -> "plasys_mobile.dll"
        else -> "libplasys_mobile.so"
    },
)
val generatedBindings: File = layout.buildDirectory.dir("generated/uniffi").get().asFile

/** btleplug's Android Java sources, from the exact btleplug version in Cargo.lock. */
val droidplugJava: File by lazy {
    val out = providers.exec {
        workingDir = workspace
        commandLine("cargo", "metadata", "--format-version", "1", "--locked")
    }.standardOutput.asText.get()
    @Suppress("UNCHECKED_CAST")
    val packages = (JsonSlurper().parseText(out) as Map<String, Any?>)["packages"] as List<Map<String, Any?>>
    val btleplug = packages.firstOrNull { it["name"] == "btleplug" }
        ?: throw GradleException("btleplug is not in the workspace's cargo metadata")
    File(btleplug["manifest_path"] as String).parentFile.resolve("src/droidplug/java/src/main/java").also {
        if (!it.isDirectory) throw GradleException("btleplug's Android Java sources are not at $it")
    }
}

android {
    namespace = "org.plasys.demo"
    compileSdk = libs.versions.compileSdk.get().toInt()

    defaultConfig {
        applicationId = "org.plasys.demo"
        minSdk = libs.versions.minSdk.get().toInt()
        targetSdk = libs.versions.targetSdk.get().toInt()
        versionCode = 1
        versionName = "0.1.0"
    }

    sourceSets["main"].apply {
        java.srcDirs("src/main/kotlin", workspace.resolve("mobile-bindings/kotlin"), generatedBindings, droidplugJava)
    }
    sourceSets["test"].java.srcDirs("src/test/kotlin")

    buildTypes {
        release {
            isMinifyEnabled = true
            proguardFiles(getDefaultProguardFile("proguard-android-optimize.txt"), "proguard-rules.pro")
        }
    }

    compileOptions {
        sourceCompatibility = JavaVersion.VERSION_17
        targetCompatibility = JavaVersion.VERSION_17
    }

    testOptions {
        unitTests.isIncludeAndroidResources = true
        unitTests.all {
            // The JVM tests drive the real library built for this computer.
            it.systemProperty("jna.library.path", hostLibDir.absolutePath)
            it.dependsOn(cargoHostBuild)
        }
    }

    packaging {
        // Keep the Rust library's symbols out of the APK (stripped with the NDK's tools).
        jniLibs.keepDebugSymbols.clear()
    }
}

kotlin {
    jvmToolchain(17)
}

cargoNdk {
    module = "../.."                        // the workspace, from android-demo/app
    librariesNames = arrayListOf("libplasys_mobile.so")
    targets = arrayListOf("arm64", "arm", "x86_64")
    extraCargoBuildArguments = arrayListOf("-p", "plasys-mobile", "--locked")
}

val cargoHostBuild by tasks.registering(Exec::class) {
    description = "Builds libplasys_mobile for this computer (bindings generation, JVM tests)"
    workingDir = workspace
    commandLine("cargo", "build", "-p", "plasys-mobile", "--locked")
    outputs.file(hostLib)
    outputs.upToDateWhen { false } // cargo knows what is up to date
}

val generateUniffiBindings by tasks.registering(Exec::class) {
    description = "Generates the Kotlin bindings from the built library (UniFFI library mode)"
    dependsOn(cargoHostBuild)
    workingDir = workspace.resolve("mobile-bindings") // bindgen runs `cargo metadata` from here
    commandLine(
        "cargo", "run", "-q", "-p", "uniffi-bindgen", "--locked", "--",
        "generate", "--library", hostLib.absolutePath, "--language", "kotlin", "--out-dir", generatedBindings.absolutePath,
    )
    inputs.file(hostLib)
    outputs.dir(generatedBindings)
}

tasks.named("preBuild") { dependsOn(generateUniffiBindings) }

dependencies {
    implementation(libs.kotlinx.coroutines.core)
    implementation(libs.kotlinx.coroutines.android)
    // JNA for Android: the AAR carries libjnidispatch.so per ABI.
    implementation("${libs.jna.get()}@aar")

    testImplementation(libs.junit)
    testImplementation(libs.kotlinx.coroutines.test)
    testImplementation(libs.robolectric)
    // On the JVM the plain jar (with the host's libjnidispatch) replaces the AAR.
    testImplementation(libs.jna)
}
