// The statistics of one case at one speed (case_statistics.h).
#include "case_statistics.h"

#include <algorithm>

namespace periscale::workflows::detail {
using randomfields::summarize;

CaseColumns case_columns(const std::vector<Loaded>& rs) {
  CaseColumns c;
  for (const auto& l : rs) {
    if (std::isfinite(l.wave_speed)) c.wave.push_back(l.wave_speed);
    c.damage.push_back(l.damage);
    c.spall_mass.push_back(l.spall_mass);
    c.spall.push_back(l.spall);
    c.plane.push_back(l.damage_plane);
    c.ejection.push_back(l.ejection);
  }
  for (const auto& l : rs)
    if (std::isfinite(l.bulk_front)) c.front.push_back(l.bulk_front);
  return c;
}

CaseStats case_statistics(const std::vector<Loaded>& rs, const CaseColumns& col,
                          const Loaded* naive, double paper) {
  CaseStats st;
  st.n = rs.size();
  std::vector<double> sv;
  for (const auto& l : rs) {
    st.spalls += l.spall;
    st.plane_spalls += l.damage_plane;
    st.ejections += l.ejection;
    if (l.spall) sv.push_back(l.spall_velocity);
    st.seconds += l.seconds / double(rs.size());
  }
  st.wave = summarize(col.wave);
  if (!col.front.empty()) st.front = summarize(col.front);
  {
    std::vector<double> em, bj, aj;
    for (const auto& l : rs) {
      if (std::isfinite(l.ejection_mass)) em.push_back(l.ejection_mass);
      if (std::isfinite(l.before_joint)) bj.push_back(l.before_joint);
      if (std::isfinite(l.across_joint)) aj.push_back(l.across_joint);
    }
    if (!em.empty()) st.ejection_mass = summarize(em).mean;
    if (!bj.empty()) st.before_joint = summarize(bj).mean;
    if (!aj.empty()) st.across_joint = summarize(aj).mean;
  }
  st.damage = summarize(col.damage);
  st.spall_mass = summarize(col.spall_mass);
  if (!sv.empty()) st.spall_velocity = summarize(sv).mean;
  st.paper = paper;
  st.has_naive = naive != nullptr;
  if (naive) {
    st.naive_wave = naive->wave_speed;
    st.naive_stderr = naive->fit_stderr;
    st.naive_spall = naive->spall;
    st.naive_plane = naive->damage_plane;
    st.naive_ejection = naive->ejection;
    st.diff = st.wave.mean - st.naive_wave;
    const double ci_fit = std::isfinite(naive->fit_stderr) ? 1.96 * naive->fit_stderr : 0.;
    st.diff_ci = std::sqrt(std::pow(st.wave.n > 1 ? st.wave.ci95 : 0., 2) + ci_fit * ci_fit);
    st.naive_front = naive->bulk_front;
    if (!col.front.empty() && std::isfinite(naive->bulk_front)) {
      st.front_diff = st.front.mean - naive->bulk_front;
      const double cf =
          std::isfinite(naive->bulk_front_stderr) ? 1.96 * naive->bulk_front_stderr : 0.;
      st.front_diff_ci =
          std::sqrt(std::pow(col.front.size() > 1 ? st.front.ci95 : 0., 2) + cf * cf);
    }
  }
  return st;
}

} // namespace periscale::workflows::detail
