"""coupled-dmp station: the Drake world (two iiwa arms, objects, sensors), scenarios, the epoch
harness and the command line.

Importing this package does not import Drake; the modules that need it do.
"""
