# Example programs. Those that simulate the plant with CVODE need SUNDIALS.
cotrack_add_executable(demo demo.cpp)
