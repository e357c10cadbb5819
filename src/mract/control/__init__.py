"""mract.control"""
