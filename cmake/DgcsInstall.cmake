# Install rules and the package config (find_package(dgcs)).
