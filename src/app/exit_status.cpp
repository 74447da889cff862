#include "app/exit_status.hpp"

#include "app/input_reader.hpp"
#include "run/contact_module.hpp"

namespace polydem::app {

ExitStatus exit_status_of(const std::exception& e) {
  if (dynamic_cast<const SafetyStop*>(&e)) return ExitStatus::safety_stop;
  if (dynamic_cast<const DataError*>(&e)) return ExitStatus::data;
  if (dynamic_cast<const InputError*>(&e) || dynamic_cast<const std::invalid_argument*>(&e))
    return ExitStatus::input;
  return ExitStatus::failure;
}

ExitStatus exit_status_of_cli(int cli11_exit_code) {
  return cli11_exit_code == 0 ? ExitStatus::success : ExitStatus::input;
}

}  // namespace polydem::app
