/* The list of styles the plugin registers (filled by bsem_plugin.cpp). */
#ifndef BSEM_STYLES_H
#define BSEM_STYLES_H

#include <string>
#include <vector>

const std::vector<std::string> &bsem_registered_styles();

#endif
