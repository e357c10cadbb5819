"""mract.sysid"""
