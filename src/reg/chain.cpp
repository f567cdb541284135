#include "src/reg/chain.hpp"

#include <algorithm>
#include <cstdio>

#include "src/plan/scenario.hpp"
#include "src/reg/utc_time.hpp"

namespace pcnl::reg {

namespace {

ChainVerdict refuse(ChainCheck c, std::string why) { return {false, c, std::move(why)}; }

std::string q(const std::string& s) { return "\"" + s + "\""; }

std::string figure(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.4g", v);
  return b;
}

bool time_of(const std::string& text, std::int64_t& s) { return parse_utc(text, s); }

ChainVerdict check_calibration(const ChainInputs& in, std::int64_t& cal_time) {
  const CalibrationRecord& c = *in.cal;
  if (c.tool_id != in.tool_id) {
    return refuse(ChainCheck::calibration_tool, "the calibration is for tool id " + q(c.tool_id) + ", the mounted tool is " +
                                                    q(in.tool_id) + ": calibrate this tool");
  }
  if (c.robot_serial != in.robot_serial) {
    return refuse(ChainCheck::calibration_robot, "the calibration is for robot serial " + q(c.robot_serial) +
                                                     ", the connected robot is " + q(in.robot_serial) + ": calibrate on this robot");
  }
  if (!time_of(c.created, cal_time)) {
    return refuse(ChainCheck::calibration_future, "the calibration's created time " + q(c.created) + " is not a UTC time");
  }
  if (cal_time > in.now_s) {
    return refuse(ChainCheck::calibration_future, "the calibration was created " + c.created + ", after now (" +
                                                      format_utc(in.now_s) + "): is the clock right?");
  }
  const double age_days = static_cast<double>(in.now_s - cal_time) / 86400.0;
  if (age_days > in.cal_max_age_days) {
    return refuse(ChainCheck::calibration_age, "the calibration of " + c.created + " is " + figure(age_days) +
                                                   " days old (max_age_days " + figure(in.cal_max_age_days) + "): calibrate again");
  }
  return {true, ChainCheck::none, ""};
}

ChainVerdict check_registration(const ChainInputs& in, std::int64_t cal_time) {
  const RegistrationRecord& r = *in.reg;
  const CalibrationRecord& c = *in.cal;
  if (r.calibration_hash != c.hash) {
    return refuse(ChainCheck::calibration_hash, "the registration cites calibration " + plan::hash_hex(r.calibration_hash) +
                                                    ", the calibration in use is " + plan::hash_hex(c.hash) + ": register again");
  }
  std::int64_t created = 0, verified = 0;
  if (!time_of(r.created, created)) {
    return refuse(ChainCheck::registration_future, "the registration's created time " + q(r.created) + " is not a UTC time");
  }
  if (created < cal_time) {
    return refuse(ChainCheck::registration_before_calibration, "the registration (" + r.created +
                                                                   ") is older than its calibration (" + c.created +
                                                                   "): register again");
  }
  const bool has_verified = r.verified && time_of(r.verified_at, verified);
  const std::int64_t since = has_verified ? std::max(created, verified) : created;
  if (since > in.now_s) {
    return refuse(ChainCheck::registration_future, "the registration is dated " + format_utc(since) + ", after now (" +
                                                       format_utc(in.now_s) + "): is the clock right?");
  }
  const double age_min = static_cast<double>(in.now_s - since) / 60.0;
  if (age_min > in.max_age_min) {
    return refuse(ChainCheck::registration_age, std::string("the registration, ") + (has_verified ? "verified " : "created ") +
                                                    format_utc(since) + ", is " + figure(age_min) + " min old (max_age_min " +
                                                    figure(in.max_age_min) + "): register verify again");
  }
  if (!r.verified) return refuse(ChainCheck::not_verified, "the registration is not verified: register verify");
  if (in.suspect) {
    return refuse(ChainCheck::suspect, "the registration is suspect after a fault (e-stop or collision since its verification " +
                                           r.verified_at + "): register verify again");
  }
  if (r.scenario_hash != in.scenario_hash) {
    return refuse(ChainCheck::scenario_hash, "the registration was made for scenario " + q(r.scenario) + " with hash " +
                                                 plan::hash_hex(r.scenario_hash) + ", the loaded scenario's hash is " +
                                                 plan::hash_hex(in.scenario_hash));
  }
  if (in.path_scenario_hash != 0 && in.path_scenario_hash != r.scenario_hash) {
    return refuse(ChainCheck::path_hash, "the path was planned on scenario hash " + plan::hash_hex(in.path_scenario_hash) +
                                             ", the registration's scenario hash is " + plan::hash_hex(r.scenario_hash));
  }
  return {true, ChainCheck::none, ""};
}

}  // namespace

const char* chain_check_name(ChainCheck c) noexcept {
  switch (c) {
    case ChainCheck::none: return "none";
    case ChainCheck::no_calibration: return "no_calibration";
    case ChainCheck::calibration_tool: return "calibration_tool";
    case ChainCheck::calibration_robot: return "calibration_robot";
    case ChainCheck::calibration_future: return "calibration_future";
    case ChainCheck::calibration_age: return "calibration_age";
    case ChainCheck::no_registration: return "no_registration";
    case ChainCheck::calibration_hash: return "calibration_hash";
    case ChainCheck::registration_before_calibration: return "registration_before_calibration";
    case ChainCheck::registration_future: return "registration_future";
    case ChainCheck::registration_age: return "registration_age";
    case ChainCheck::not_verified: return "not_verified";
    case ChainCheck::suspect: return "suspect";
    case ChainCheck::scenario_hash: return "scenario_hash";
    case ChainCheck::path_hash: return "path_hash";
  }
  return "?";
}

ChainVerdict check_chain(const ChainInputs& in) {
  if (in.cal == nullptr) return refuse(ChainCheck::no_calibration, "no tool calibration: calibrate, or calibrate use FILE");
  std::int64_t cal_time = 0;
  if (ChainVerdict v = check_calibration(in, cal_time); !v.ok) return v;
  if (in.reg == nullptr) return refuse(ChainCheck::no_registration, "no registration: register, or register use FILE");
  return check_registration(in, cal_time);
}

}  // namespace pcnl::reg
