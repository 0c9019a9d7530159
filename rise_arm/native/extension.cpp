// The module rise_arm.native._calls, whose library also holds the C functions of pinocchio_calls.cpp.
//
// Python imports it to load the library; rise_arm.native then finds the C functions by name. The
// module records the Pinocchio version whose headers it was compiled against, which the loader
// compares with the running Pinocchio's before any call.
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <pinocchio/config.hpp>

static struct PyModuleDef calls_module = {
    PyModuleDef_HEAD_INIT, "_calls", "Pinocchio's aba and joint-torque regressor as C functions.", -1, nullptr,
};

PyMODINIT_FUNC PyInit__calls(void) {
  PyObject* module = PyModule_Create(&calls_module);
  if (module != nullptr && (PyModule_AddStringConstant(module, "pinocchio_version", PINOCCHIO_VERSION) < 0 ||
                            PyModule_AddStringConstant(module, "source_digest", RISE_ARM_SOURCE) < 0)) {
    Py_DECREF(module);
    return nullptr;
  }
  return module;
}
