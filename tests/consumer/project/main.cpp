// A consumer of the installed package: decodes nothing, but links the sensor model and uses it.
#include <iostream>
#include <sensor_model/calibration.hpp>  // installed under include/zenea/

int main() {
  const auto& calibration = zenea::sensor::default_hdl64e_calibration();
  std::cout << calibration.lasers.size() << " lasers\n";
  return calibration.lasers.size() == 64 ? 0 : 1;
}
