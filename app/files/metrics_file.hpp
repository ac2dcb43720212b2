// metrics.json, the replication's numbers (motorlab-cli replicate; report.md is written from
// them), format "motorlab-metrics", version 1:
//
//   {"format": "motorlab-metrics", "version": 1, "device": "...", "schedule": "paper",
//    "mpc": {"Np": 30, "Nc": 4, "Ts_s": 0.02, "R": 0.1, ...},
//    "identification": {"order": 4, "fit_estimation_percent": [...], ...},
//    "tracking": {"step_sensorless": {"final_error_m": 0.03, ...}, ...},
//    "retried_runs": [...], "model_only": {...}, "figures": [{"name": ..., "csv": ...}, ...]}
//
// In memory it is the QJsonObject app::workflow builds. Read strictly: each section's keys,
// types and ranges (fits at most 100 %, Np within SET_MPC's range, the schedule one of paper
// or short, every metric a number); an error names the file and the key. Version 0, the
// files before the format key, still loads.
#pragma once

#include <QJsonObject>
#include <QString>

namespace motorlab::app {

bool writeMetricsFile(const QJsonObject& metrics, const QString& path, QString& error);
// The metrics without format and version; errors start with the path, once.
bool readMetricsFile(const QString& path, QJsonObject& metrics, QString& error);
bool metricsFromJson(const std::string& text, QJsonObject& metrics, QString& error);

}  // namespace motorlab::app
