// metrics.json, the replication's numbers (motorlab-cli replicate; report.md is written from
// them), format "motorlab-metrics", version 2 (1: without the estimator comparison):
//
//   {"format": "motorlab-metrics", "version": 2, "device": "...", "schedule": "paper",
//    "mpc": {"Np": 30, "Nc": 4, "Ts_s": 0.02, "R": 0.1, ...},
//    "identification": {"order": 4, "fit_estimation_percent": [...], ...},
//    "tracking": {"step_sensorless": {"final_error_m": 0.03, ...}, ...},
//    "retried_runs": [...], "model_only": {...}, "figures": [{"name": ..., "csv": ...}, ...],
//    "estimators": {"sensorless": {"step_final_error_m": {"0.2": -0.1, "0.5": ..., "1": ...,
//                                                         "2": ..., "5": ...},
//                                  "sine_preview_rms_m": 0.11, "sine_estimate_rms_m": 0.1,
//                                  "drift_m_per_min": 0.3}, "friction": {...}, ...},
//    "estimator_runs": {"step_s": 15, "sine_s": 30, "drift_s": 600},
//    "friction_fit": {"dead_band_percent": 2, "level_positive_percent": 2.5,
//                     "level_negative_percent": -2.5},
//    "armature": {"resistance_ohm": 0.6, "inductance_h": 0.0015, "back_emf_v_s_per_m": 3.88,
//                 "residual_rms_v": 0.05},
//    "notes": ["..."]}
//
// "armature" (optional, as "friction_fit": the current estimator's identified constants) beside
// it. "estimators" (optional: files before the comparison have none) is keyed by the names of
// core/protocol/estimator_names.hpp; each holds every key shown, a step's final error signed
// (encoder − target over the run's last second), the RMS values and the drift >= 0, and
// "current" also "mismatch" with the same keys.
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
