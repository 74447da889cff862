#include "io/dump_output.hpp"

#include <algorithm>
#include <iomanip>

#include "io/atomic_file.hpp"

namespace polydem::app {

const std::vector<std::string>& dump_field_names() {
  static const std::vector<std::string> names{"id",    "radius",           "position", "velocity",
                                              "angular_velocity", "force", "torque",   "contacts"};
  return names;
}

DumpOutput::DumpOutput(std::string directory, std::int64_t interval, std::vector<std::string> fields,
                       ContactCounter contact_counts)
    : directory_(std::move(directory)), interval_(interval), fields_(std::move(fields)),
      contact_counts_(std::move(contact_counts)) {}

// After the set-up force pass, so that the step-0 dump has its forces and torques.
void DumpOutput::after_setup(SimulationState& state) {
  if (state.step == 0) write(state);  // later stages start where an earlier one wrote
}

void DumpOutput::end_of_step(SimulationState& state) {
  if (state.step % interval_ == 0) write(state);
}

void DumpOutput::write(const SimulationState& state) const {
  const HostParticles p = state.particles.copy_to_host();
  std::vector<int> contacts;
  const bool want_contacts = std::find(fields_.begin(), fields_.end(), "contacts") != fields_.end();
  if (want_contacts && contact_counts_) {
    const auto counts = Kokkos::create_mirror_view_and_copy(HostSpace(), contact_counts_(state));
    contacts.assign(counts.data(), counts.data() + counts.extent(0));
  }
  AtomicFile file(directory_ + "/dump_" + std::to_string(state.step) + ".csv");
  std::ostream& out = file.stream();
  out << std::setprecision(17);
  const char* axes[3] = {"x", "y", "z"};
  bool first = true;
  for (const auto& f : fields_) {
    if (f == "id" || f == "radius" || f == "contacts") {
      out << (first ? "" : ",") << f;
    } else {
      for (int d = 0; d < 3; ++d) out << (first && d == 0 ? "" : ",") << f << "_" << axes[d];
    }
    first = false;
  }
  out << "\n";
  // Rows in global-id order: independent of the internal (locality) order.
  std::vector<std::size_t> order(p.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return p.id[a] < p.id[b]; });
  for (std::size_t i : order) {
    first = true;
    for (const auto& f : fields_) {
      const char* sep = first ? "" : ",";
      first = false;
      const Vec3* v = f == "position" ? &p.position[i]
                      : f == "velocity" ? &p.velocity[i]
                      : f == "angular_velocity" ? &p.angular_velocity[i]
                      : f == "force" ? &p.force[i]
                      : f == "torque" ? &p.torque[i]
                                      : nullptr;
      if (v) {
        out << sep << (*v)[0] << "," << (*v)[1] << "," << (*v)[2];
      } else if (f == "id") {
        out << sep << p.id[i];
      } else if (f == "radius") {
        out << sep << p.radius[i];
      } else {
        out << sep << (contacts.empty() ? 0 : contacts[i]);
      }
    }
    out << "\n";
  }
  file.commit();
}

}  // namespace polydem::app
