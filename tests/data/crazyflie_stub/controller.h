/* Stand-in for the firmware's src/modules/interface/controller/controller.h: the out-of-tree
 * controller's three entry points (see stabilizer_types.h here). */
#ifndef AQ_STUB_CONTROLLER_H
#define AQ_STUB_CONTROLLER_H
#include "stabilizer_types.h"
void controllerOutOfTreeInit(void);
bool controllerOutOfTreeTest(void);
void controllerOutOfTree(control_t *control, const setpoint_t *setpoint, const sensorData_t *sensors,
                         const state_t *state, const stabilizerStep_t stabilizerStep);
#endif
