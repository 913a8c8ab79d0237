<?xml version="1.0" encoding="UTF-8"?>
<!--
  The pinned jars that android-demo/check.sh compiles and tests the app against, without the
  Android SDK: the Android framework API (Robolectric's android-all, API 34), coroutines, JNA,
  JUnit and Robolectric. check.sh runs `mvn dependency:copy-dependencies` on this file into
  android-demo/build/; nothing here is built by Maven. Keep the versions in step with
  gradle/libs.versions.toml (the Gradle build a user with the SDK runs).
-->
<project xmlns="http://maven.apache.org/POM/4.0.0"
         xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
         xsi:schemaLocation="http://maven.apache.org/POM/4.0.0 http://maven.apache.org/xsd/maven-4.0.0.xsd">
  <modelVersion>4.0.0</modelVersion>
  <groupId>org.plasys</groupId>
  <artifactId>android-demo-classpath</artifactId>
  <version>0</version>
  <packaging>pom</packaging>

  <properties>
    <android.all.version>14-robolectric-10818077</android.all.version>
    <coroutines.version>1.10.2</coroutines.version>
    <jna.version>5.19.1</jna.version>
    <junit.version>4.13.2</junit.version>
    <robolectric.version>4.18.1</robolectric.version>
    <!-- The framework Robolectric runs the Activities on (its SDK 35 sandbox: 4.18.1's SDK 34
         sandbox fails on ShadowVirtualDeviceManager, a class of API 35). check.sh moves it
         out of the classpath into Robolectric's offline dependency directory. -->
    <robolectric.sdk.version>15-robolectric-14663667-2-i7</robolectric.sdk.version>
  </properties>

  <dependencies>
    <!-- compile: the Android framework API (android.jar equivalent) -->
    <dependency>
      <groupId>org.robolectric</groupId>
      <artifactId>android-all</artifactId>
      <version>${android.all.version}</version>
      <scope>provided</scope>
    </dependency>
    <dependency>
      <groupId>org.jetbrains.kotlinx</groupId>
      <artifactId>kotlinx-coroutines-core-jvm</artifactId>
      <version>${coroutines.version}</version>
    </dependency>
    <dependency>
      <groupId>org.jetbrains.kotlinx</groupId>
      <artifactId>kotlinx-coroutines-android</artifactId>
      <version>${coroutines.version}</version>
    </dependency>
    <dependency>
      <groupId>net.java.dev.jna</groupId>
      <artifactId>jna</artifactId>
      <version>${jna.version}</version>
    </dependency>
    <!-- tests -->
    <dependency>
      <groupId>junit</groupId>
      <artifactId>junit</artifactId>
      <version>${junit.version}</version>
      <scope>test</scope>
    </dependency>
    <dependency>
      <groupId>org.jetbrains.kotlinx</groupId>
      <artifactId>kotlinx-coroutines-test-jvm</artifactId>
      <version>${coroutines.version}</version>
      <scope>test</scope>
    </dependency>
    <dependency>
      <groupId>org.robolectric</groupId>
      <artifactId>robolectric</artifactId>
      <version>${robolectric.version}</version>
      <scope>test</scope>
    </dependency>
    <dependency>
      <groupId>org.robolectric</groupId>
      <artifactId>android-all-instrumented</artifactId>
      <version>${robolectric.sdk.version}</version>
      <scope>test</scope>
    </dependency>
  </dependencies>
</project>
