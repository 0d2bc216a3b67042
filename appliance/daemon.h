#pragma once

namespace facekiosk::appliance {

/**
 * \brief facekioskd and `facekiosk run`: parse the options, load the configuration, build the components,
 * run the appliance. \return the exit status: 0 clean stop, 1 runtime failure, 2 usage or configuration error
 */
int runDaemon(int argc, char **argv);

} /* namespace facekiosk::appliance */
