#include "tools/pcnl-ik/ik_tool.hpp"
namespace pcnl::tools {
int IkTool::demo(const cli::Args&) const { return 0; }
}
