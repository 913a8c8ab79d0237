//! Recordings: CSV import of IMU files (ours and other IMUs'), raw frame logs.
