# tests for nmea
