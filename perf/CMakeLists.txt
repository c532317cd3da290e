# perf harness comes with the OpenCL backend issue
