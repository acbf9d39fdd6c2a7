/* The smallest VRProp client: checks the ABI and prints what the plugin was built with. */
#include <stdio.h>

#include "vrprop.h"

int main(void) {
  if (vrp_check_api_version(VRP_API_VERSION) != VRP_OK) {
    fprintf(stderr, "vrprop: %s\n", vrp_last_error());
    return 1;
  }
  printf("%s\n", vrp_build_info());
  return 0;
}
